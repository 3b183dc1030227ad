//! Random terrains to train and test on, drawn deterministically from a 64-bit seed.
//!
//! # Distributions
//!
//! The ground is flat (level 0) up to the first edge at `start`; each later edge follows the one
//! before it by a gap drawn uniformly from `[min_gap, max_gap]`. Each obstacle is one of:
//!
//! - **step**: the level changes by `s·u·max_height`, the sign `s` ±1 with equal odds and `u`
//!   uniform in `[0, 1)`: a random walk of up- and down-steps;
//! - **stair**: the level rises by `u·max_height`;
//! - **pit**: the level drops by `u·max_height`, and after the next gap climbs back to where it
//!   was (two edges).
//!
//! `steps`, `stairs` and `pits` use only that obstacle; `mixed` picks one of the three for each
//! obstacle with equal odds. `paper-steps` is no draw: the paper's Fig. 7 course
//! ([`Terrain::three_steps`]) at `height`, whatever the seed. Every edge position is rounded to 1 mm and every level to 0.1 mm,
//! so the TOML file reads plainly and parses back to the same terrain.
//!
//! # Reproducibility contract
//!
//! Numbers come from [`ChaCha8Rng`] seeded with `seed`, each uniform taken as
//! `(next_u64() >> 11) · 2⁻⁵³`. Per obstacle, in order: the kind (`mixed` only), the gap before
//! it, the sign (`step` only), the size, and for a pit the gap to its far edge. The same seed and
//! settings give the same terrain on any machine.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Edge, Terrain};
use crate::error::{check, CoreError};

/// What a random terrain is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RandomKind {
    /// Up- and down-steps (a random walk of the level).
    Steps,
    /// Up-steps only.
    Stairs,
    /// Pits: a down-step, then an up-step back.
    Pits,
    /// Each obstacle a step, a stair or a pit, with equal odds.
    Mixed,
    /// The paper's Fig. 7 course: three up-steps of `height` at 0.6, 1.2 and 1.8 m.
    PaperSteps,
}

impl RandomKind {
    /// Parses `steps`, `stairs`, `pits` or `mixed`.
    pub fn parse(name: &str) -> Result<Self, CoreError> {
        match name {
            "steps" => Ok(RandomKind::Steps),
            "stairs" => Ok(RandomKind::Stairs),
            "pits" => Ok(RandomKind::Pits),
            "mixed" => Ok(RandomKind::Mixed),
            "paper-steps" => Ok(RandomKind::PaperSteps),
            _ => Err(CoreError::invalid(
                "kind",
                format!("{name:?}"),
                "must be steps, stairs, pits, mixed or paper-steps",
            )),
        }
    }

    /// The name [`RandomKind::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            RandomKind::Steps => "steps",
            RandomKind::Stairs => "stairs",
            RandomKind::Pits => "pits",
            RandomKind::Mixed => "mixed",
            RandomKind::PaperSteps => "paper-steps",
        }
    }
}

/// The settings of a random terrain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomTerrain {
    /// What it is made of.
    pub kind: RandomKind,
    /// Obstacles (a pit counts once), 1..=1000.
    pub count: usize,
    /// Largest level change of one obstacle, m, in (0, 0.2].
    pub max_height: f64,
    /// Shortest gap between edges, m, in [0.01, 10].
    pub min_gap: f64,
    /// Longest gap between edges, m, in [min_gap, 10].
    pub max_gap: f64,
    /// Where the first edge is, m, in [0, 100] (flat ground before it).
    pub start: f64,
    /// Step height of `paper-steps`, m, within ±0.2 (negative for down-steps).
    pub height: f64,
}

impl Default for RandomTerrain {
    fn default() -> Self {
        RandomTerrain {
            kind: RandomKind::Mixed,
            count: 5,
            max_height: 0.03,
            min_gap: 0.3,
            max_gap: 0.8,
            start: 0.5,
            height: 0.02,
        }
    }
}

/// A uniform f64 in `[0, 1)` from the top 53 bits of one `next_u64`.
fn uniform(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `v` rounded to `1/per_unit`; dividing by the exact integer gives the double nearest the
/// decimal, so it prints short.
fn round_to(v: f64, per_unit: f64) -> f64 {
    (v * per_unit).round() / per_unit
}

impl RandomTerrain {
    /// Checks every setting; errors name the setting as the CLI flag does.
    pub fn validate(&self) -> Result<(), CoreError> {
        // Checked for every kind, though only paper-steps reads it: a bad value is never silent.
        check("height", self.height, self.height.abs() <= 0.2, "must be within ±0.2 m")?;
        if self.kind == RandomKind::PaperSteps {
            return Ok(());
        }
        if !(1..=1000).contains(&self.count) {
            return Err(CoreError::invalid("count", self.count, "must be in 1..=1000"));
        }
        check("max_height", self.max_height, self.max_height > 0.0 && self.max_height <= 0.2, "must be in (0, 0.2] m")?;
        check("min_gap", self.min_gap, (0.01..=10.0).contains(&self.min_gap), "must be in [0.01, 10] m")?;
        check(
            "max_gap",
            self.max_gap,
            self.max_gap >= self.min_gap && self.max_gap <= 10.0,
            &format!("must be in [min_gap, 10] m (min_gap = {})", self.min_gap),
        )?;
        check("start", self.start, (0.0..=100.0).contains(&self.start), "must be in [0, 100] m")?;
        let reach = self.count as f64 * self.max_height;
        if self.kind != RandomKind::Pits && reach > 10.0 {
            return Err(CoreError::invalid(
                "count",
                self.count,
                &format!("count × max_height = {reach} m must stay within the terrain's ±10 m"),
            ));
        }
        Ok(())
    }

    /// The terrain for `seed`; it always passes [`Terrain::validate`].
    pub fn generate(&self, seed: u64) -> Result<Terrain, CoreError> {
        self.validate()?;
        if self.kind == RandomKind::PaperSteps {
            return Terrain::three_steps(self.height);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut edges = Vec::with_capacity(2 * self.count);
        let (mut x, mut level) = (self.start, 0.0_f64);
        let gap = |rng: &mut ChaCha8Rng| self.min_gap + uniform(rng) * (self.max_gap - self.min_gap);
        for i in 0..self.count {
            let kind = match self.kind {
                RandomKind::Mixed => [RandomKind::Steps, RandomKind::Stairs, RandomKind::Pits]
                    [((uniform(&mut rng) * 3.0) as usize).min(2)],
                k => k,
            };
            if i > 0 {
                x += gap(&mut rng);
            }
            let sign = if kind == RandomKind::Steps && uniform(&mut rng) < 0.5 { -1.0 } else { 1.0 };
            let size = uniform(&mut rng) * self.max_height;
            let edge = |x: f64, height: f64| Edge { x: round_to(x, 1e3), height: round_to(height, 1e4) };
            match kind {
                RandomKind::Pits => {
                    edges.push(edge(x, level - size));
                    x += gap(&mut rng);
                    edges.push(edge(x, level));
                }
                _ => {
                    level += sign * size;
                    edges.push(edge(x, level));
                }
            }
        }
        let name = format!(
            "random {} seed {seed}: count {}, max_height {} m, gaps {}..{} m, start {} m",
            self.kind.name(),
            self.count,
            self.max_height,
            self.min_gap,
            self.max_gap,
            self.start
        );
        Terrain::new(&name, edges)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rises(t: &Terrain) -> Vec<f64> {
        let mut prev = 0.0;
        t.edges
            .iter()
            .map(|s| {
                let r = s.height - prev;
                prev = s.height;
                r
            })
            .collect()
    }

    #[test]
    fn same_seed_same_terrain_other_seed_other_terrain() {
        let spec = RandomTerrain::default();
        assert_eq!(spec.generate(7).unwrap(), spec.generate(7).unwrap());
        assert_ne!(spec.generate(7).unwrap().edges, spec.generate(8).unwrap().edges);
    }

    #[test]
    fn every_kind_keeps_to_its_bounds() {
        for kind in [RandomKind::Steps, RandomKind::Stairs, RandomKind::Pits, RandomKind::Mixed] {
            let spec = RandomTerrain {
                kind,
                count: 12,
                max_height: 0.05,
                min_gap: 0.2,
                max_gap: 0.6,
                start: 0.4,
                ..Default::default()
            };
            for seed in 0..50 {
                let t = spec.generate(seed).unwrap();
                t.validate().unwrap();
                assert_eq!(t.edges[0].x, 0.4);
                let edges = if kind == RandomKind::Pits { 24 } else { 12 };
                assert!(kind == RandomKind::Mixed || t.edges.len() == edges, "{kind:?}: {} edges", t.edges.len());
                for w in t.edges.windows(2) {
                    let g = w[1].x - w[0].x;
                    assert!((0.2 - 1e-3..=0.6 + 1e-3).contains(&g), "{kind:?} seed {seed}: gap {g}");
                }
                for r in rises(&t) {
                    assert!(r.abs() <= 0.05 + 1e-4, "{kind:?} seed {seed}: rise {r}");
                    if kind == RandomKind::Stairs {
                        assert!(r >= 0.0, "a stair went down: {r}");
                    }
                }
                if kind == RandomKind::Pits {
                    // Every pit climbs back to level 0.
                    assert!(t.edges.chunks(2).all(|p| p[0].height <= 0.0 && p[1].height == 0.0));
                }
            }
        }
    }

    #[test]
    fn sizes_fill_their_range() {
        // Over many obstacles, steps go both ways and reach close to the largest rise.
        let spec = RandomTerrain { kind: RandomKind::Steps, count: 300, ..Default::default() };
        let r = rises(&spec.generate(1).unwrap());
        assert!(r.iter().any(|&v| v > 0.028) && r.iter().any(|&v| v < -0.028));
        let ups = r.iter().filter(|&&v| v > 0.0).count();
        assert!((110..190).contains(&ups), "{ups} of 300 steps up");
    }

    #[test]
    fn bad_settings_are_named() {
        let d = RandomTerrain::default();
        let cases = [
            (RandomTerrain { count: 0, ..d }, "count = 0"),
            (RandomTerrain { max_height: 0.0, ..d }, "max_height = 0"),
            (RandomTerrain { max_height: f64::NAN, ..d }, "max_height = NaN"),
            (RandomTerrain { min_gap: 0.001, ..d }, "min_gap = 0.001"),
            (RandomTerrain { max_gap: 0.2, ..d }, "max_gap = 0.2"),
            (RandomTerrain { start: -1.0, ..d }, "start = -1"),
            (RandomTerrain { kind: RandomKind::Stairs, count: 1000, max_height: 0.2, ..d }, "count = 1000"),
        ];
        for (spec, needle) in cases {
            let msg = spec.generate(0).unwrap_err().to_string();
            assert!(msg.contains(needle), "{needle}: {msg}");
        }
        let paper = RandomTerrain { kind: RandomKind::PaperSteps, height: 0.03, count: 0, ..d };
        assert_eq!(paper.generate(5).unwrap(), Terrain::three_steps(0.03).unwrap());
        let msg = RandomTerrain { height: 0.5, ..paper }.generate(0).unwrap_err().to_string();
        assert!(msg.contains("height = 0.5"), "{msg}");
        assert!(RandomKind::parse("hills").unwrap_err().to_string().contains("kind = \"hills\""));
    }
}
