//! Piecewise-constant ground (MODEL.md §6): level 0 from −∞, then edges `(x_i, height_i)` with
//! strictly increasing `x_i`; from `x_i` on the ground is at `height_i` (absolute, m). An edge is
//! one level change (written `[[edge]]`; terrain files of older hoppers call it `[[step]]`, still
//! read).

use serde::{Deserialize, Serialize};

use crate::error::{check, CoreError};

mod random;
pub use random::{RandomKind, RandomTerrain};

/// One edge of the ground: from `x` on, the ground is at `height`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Edge {
    /// Where the new level starts, m.
    pub x: f64,
    /// The new level, m (absolute; the start level is 0).
    pub height: f64,
}

/// The ground profile `h(x)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Terrain {
    /// A name for the terrain.
    #[serde(default)]
    pub name: String,
    /// The edges, sorted by `x` (written `edge`; `step`, the key of older hoppers, is read).
    #[serde(default, rename = "edge", alias = "step")]
    pub edges: Vec<Edge>,
}

impl Default for Terrain {
    fn default() -> Self {
        Terrain::flat()
    }
}

impl Terrain {
    /// Flat ground at height 0.
    pub fn flat() -> Self {
        Terrain { name: "flat".into(), edges: vec![] }
    }

    /// A terrain from its edges; they must be sorted by `x` with no duplicates.
    pub fn new(name: &str, edges: Vec<Edge>) -> Result<Self, CoreError> {
        let t = Terrain { name: name.into(), edges };
        t.validate()?;
        Ok(t)
    }

    /// Parses `terrain.toml` (`name = …` and `[[edge]]` tables with `x` and `height`, m;
    /// `[[step]]`, the older name, is read too).
    pub fn from_toml_str(text: &str) -> Result<Self, CoreError> {
        let t: Terrain = crate::error::parse_toml("terrain", text)?;
        t.validate()?;
        Ok(t)
    }

    /// The terrain as `terrain.toml` text, which [`Terrain::from_toml_str`] reads back exactly.
    pub fn to_toml_string(&self) -> String {
        let mut text = toml::to_string(self).expect("a terrain's name and finite numbers always serialize");
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text
    }

    /// The paper's Fig. 7 course at one step height (m; negative for down-steps): three steps of
    /// `height` each, their edges at 0.6, 1.2 and 1.8 m, so the levels are h, 2h, 3h.
    pub fn three_steps(height: f64) -> Result<Self, CoreError> {
        check("height", height, height.abs() <= 0.2, "must be within ±0.2 m")?;
        let edges = (1..=3).map(|i| Edge { x: 0.6 * i as f64, height: height * i as f64 }).collect();
        Terrain::new(&format!("three steps of {height:+.3} m"), edges)
    }

    /// Checks that every value is finite and the edges strictly increase; errors name the edge
    /// (1-based, as in the file).
    pub fn validate(&self) -> Result<(), CoreError> {
        for (i, s) in self.edges.iter().enumerate() {
            let n = i + 1;
            check(&format!("edge {n}: x"), s.x, true, "")?;
            check(&format!("edge {n}: height"), s.height, s.height.abs() <= 10.0, "must be within ±10 m")?;
            if i > 0 {
                let prev = self.edges[i - 1].x;
                if s.x <= prev {
                    return Err(CoreError::invalid(
                        &format!("edge {n}: x"),
                        s.x,
                        &format!("is not after edge {i} (x = {prev}); edges must be sorted with no duplicates"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Index of the level under `x`: 0 before the first edge, `i + 1` from edge `i` on.
    pub fn segment(&self, x: f64) -> usize {
        self.edges.partition_point(|s| s.x <= x)
    }

    /// Height of level `segment` (see [`Terrain::segment`]), m.
    pub fn level(&self, segment: usize) -> f64 {
        if segment == 0 {
            0.0
        } else {
            self.edges[segment - 1].height
        }
    }

    /// Ground height under `x`, m.
    pub fn height(&self, x: f64) -> f64 {
        self.level(self.segment(x))
    }

    /// Highest ground anywhere in `[x0, x1]`, m.
    pub fn max_height(&self, x0: f64, x1: f64) -> f64 {
        let (a, b) = (self.segment(x0), self.segment(x1));
        (a..=b).map(|s| self.level(s)).fold(f64::NEG_INFINITY, f64::max)
    }

    /// The edges around level `segment`: (where it starts, where it ends), m; ±∞ at the ends.
    pub fn bounds(&self, segment: usize) -> (f64, f64) {
        let start = if segment == 0 { f64::NEG_INFINITY } else { self.edges[segment - 1].x };
        let end = self.edges.get(segment).map_or(f64::INFINITY, |s| s.x);
        (start, end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_follow_the_edges() {
        let t = Terrain::from_toml_str(
            "name = \"s\"\n[[edge]]\nx = 0.6\nheight = 0.02\n[[edge]]\nx = 1.0\nheight = -0.05\n",
        )
        .unwrap();
        assert_eq!(t.height(-5.0), 0.0);
        assert_eq!(t.height(0.6), 0.02);
        assert_eq!(t.height(0.9), 0.02);
        assert_eq!(t.height(1.0), -0.05);
        assert_eq!(t.max_height(0.5, 1.5), 0.02);
        assert_eq!(t.max_height(1.1, 1.5), -0.05);
        assert_eq!(t.bounds(1), (0.6, 1.0));
        assert_eq!(t.bounds(0), (f64::NEG_INFINITY, 0.6));
    }

    #[test]
    fn the_older_step_tables_read_as_edges_and_edges_are_written() {
        let new = "name = \"s\"\n[[edge]]\nx = 0.6\nheight = 0.02\n";
        let old = Terrain::from_toml_str(&new.replace("[[edge]]", "[[step]]")).unwrap();
        assert_eq!(old, Terrain::from_toml_str(new).unwrap());
        assert_eq!(old.to_toml_string(), format!("{}\n", new.trim_end()).replace("\n[[edge]]", "\n\n[[edge]]"));
        let both = format!("{new}[[step]]\nx = 1.0\nheight = 0.0\n");
        assert!(Terrain::from_toml_str(&both).is_err(), "edge and step tables both");
        let json: Terrain = serde_json::from_str(r#"{"name":"s","step":[{"x":0.6,"height":0.02}]}"#).unwrap();
        assert_eq!(serde_json::to_string(&json).unwrap(), r#"{"name":"s","edge":[{"x":0.6,"height":0.02}]}"#);
    }

    #[test]
    fn unsorted_duplicate_and_non_finite_edges_are_named() {
        let dup = "[[edge]]\nx = 0.5\nheight = 0.0\n[[edge]]\nx = 0.5\nheight = 0.1\n";
        let msg = Terrain::from_toml_str(dup).unwrap_err().to_string();
        assert!(msg.contains("edge 2: x = 0.5") && msg.contains("edge 1"), "{msg}");
        let unsorted = "[[edge]]\nx = 0.5\nheight = 0.0\n[[edge]]\nx = 0.4\nheight = 0.1\n";
        assert!(Terrain::from_toml_str(unsorted).unwrap_err().to_string().contains("edge 2: x = 0.4"));
        let nan = "[[edge]]\nx = nan\nheight = 0.0\n";
        assert!(Terrain::from_toml_str(nan).unwrap_err().to_string().contains("edge 1: x = NaN"));
        assert!(Terrain::from_toml_str("[[edge]]\nx = 1.0\n").unwrap_err().to_string().contains("height"));
        assert!(Terrain::from_toml_str("[[edge]]\nx = 1.0\nheight = 0.0\nwidth = 2\n").is_err());
    }

    proptest::proptest! {
        /// Any edges either validate with every lookup answering, or are refused; never a panic.
        #[test]
        fn arbitrary_edges_never_panic(raw in proptest::collection::vec((proptest::num::f64::ANY, -1.0f64..1.0), 0..6), x in -10.0f64..10.0) {
            let edges = raw.into_iter().map(|(x, height)| Edge { x, height }).collect();
            if let Ok(t) = Terrain::new("fuzz", edges) {
                let h = t.height(x);
                proptest::prop_assert!(h.is_finite());
                proptest::prop_assert!(t.max_height(x, x + 1.0) >= h);
            }
        }
    }

    #[test]
    fn three_steps_match_fig7_layout() {
        let t = Terrain::three_steps(0.02).unwrap();
        assert_eq!(t.edges.len(), 3);
        assert!((t.height(2.0) - 0.06).abs() < 1e-12);
        assert!(Terrain::three_steps(f64::INFINITY).is_err());
    }
}
