//! Training terrain sets: `--terrain` files, folders and globs, or generated terrains.

use std::path::{Path, PathBuf};

use hopper_core::terrain::{RandomKind, RandomTerrain};
use hopper_core::Terrain;

use crate::error::{CliError, CliResult};
use crate::io;

/// Most terrains one campaign trains on.
const MAX_TERRAINS: usize = 10_000;

/// The terrain flags of `hopper optimize`.
#[derive(clap::Args)]
pub struct TerrainFlags {
    /// Terrain (TOML); flat ground if omitted. Give it more than once, or a folder (its *.toml
    /// files, sorted by name) or a glob such as 'train/*.toml', to train over several: each
    /// episode draws one from the campaign seed.
    #[arg(long, value_name = "T.toml|DIR|GLOB", conflicts_with = "terrain_random")]
    terrain: Vec<String>,
    /// Train over generated terrains of this kind (steps, stairs, pits, mixed), seeds
    /// --terrain-seeds, the generator's other settings at their defaults but
    /// --terrain-max-height.
    #[arg(long, value_name = "KIND", requires = "terrain_seeds")]
    terrain_random: Option<String>,
    /// Generator seeds A:B, both included (0:99 is 100 terrains).
    #[arg(long, value_name = "A:B", requires = "terrain_random")]
    terrain_seeds: Option<String>,
    /// Largest obstacle of generated terrains, m [default: 0.03].
    #[arg(long, value_name = "M", requires = "terrain_random")]
    terrain_max_height: Option<f64>,
}

impl TerrainFlags {
    /// Whether a terrain flag was given.
    pub fn given(&self) -> bool {
        !self.terrain.is_empty() || self.terrain_random.is_some()
    }

    /// The terrains these flags name, in order; flat ground if none.
    pub fn load(&self) -> CliResult<Vec<Terrain>> {
        if let Some(kind) = &self.terrain_random {
            return self.generated(kind);
        }
        let mut paths = vec![];
        for spec in &self.terrain {
            paths.extend(expand(spec)?);
            if paths.len() > MAX_TERRAINS {
                return Err(CliError::input(format!("--terrain: more than {MAX_TERRAINS} terrains")));
            }
        }
        if paths.is_empty() {
            return Ok(vec![Terrain::flat()]);
        }
        paths.iter().map(|p| io::load_terrain(Some(p))).collect()
    }

    fn generated(&self, kind: &str) -> CliResult<Vec<Terrain>> {
        let kind = RandomKind::parse(kind).map_err(|e| CliError::input(format!("--terrain-random: {e}")))?;
        if kind == RandomKind::PaperSteps {
            return Err(CliError::input(
                "--terrain-random paper-steps: the paper's course is one terrain, with no seeds or max height; \
                 write it with `hopper terrain random --kind paper-steps --height H` and give it to --terrain",
            ));
        }
        let spec_text = self.terrain_seeds.as_deref().unwrap_or_default();
        let bad = |why: &str| CliError::input(format!("--terrain-seeds {spec_text:?}: {why}"));
        let (a, b) = spec_text.split_once(':').ok_or_else(|| bad("expected A:B"))?;
        let seed = |s: &str| s.trim().parse::<u64>().map_err(|_| bad(&format!("{s:?} is not a seed")));
        let (a, b) = (seed(a)?, seed(b)?);
        if b < a {
            return Err(bad("B is below A"));
        }
        if b - a >= MAX_TERRAINS as u64 {
            return Err(bad(&format!("more than {MAX_TERRAINS} terrains")));
        }
        let d = RandomTerrain::default();
        let spec = RandomTerrain { kind, max_height: self.terrain_max_height.unwrap_or(d.max_height), ..d };
        (a..=b)
            .map(|s| {
                spec.generate(s).map_err(|e| CliError::input(format!("--terrain-{}", e.to_string().replace('_', "-"))))
            })
            .collect()
    }
}

/// The files of one `--terrain` value: the file, a folder's *.toml files, or a glob's matches
/// (sorted); an error if none.
fn expand(spec: &str) -> CliResult<Vec<PathBuf>> {
    let path = Path::new(spec);
    let mut found = if path.is_dir() {
        let entries = std::fs::read_dir(path).map_err(|e| CliError::input(format!("--terrain {spec}: {e}")))?;
        let mut v = vec![];
        for entry in entries {
            let p = entry.map_err(|e| CliError::input(format!("--terrain {spec}: {e}")))?.path();
            if p.extension().is_some_and(|e| e == "toml") {
                v.push(p);
            }
        }
        v
    } else if path.exists() || !spec.contains(['*', '?', '[']) {
        vec![path.to_path_buf()]
    } else {
        let matches = glob::glob(spec).map_err(|e| CliError::input(format!("--terrain {spec}: {e}")))?;
        matches.filter_map(Result::ok).collect()
    };
    found.sort();
    if found.is_empty() {
        return Err(CliError::input(format!("--terrain {spec}: no terrain files there")));
    }
    Ok(found)
}
