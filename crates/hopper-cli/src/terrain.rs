//! `hopper terrain random`: a terrain drawn from the seeded generator, written as TOML.

use std::path::PathBuf;

use hopper_core::terrain::{RandomKind, RandomTerrain};

use crate::error::{CliError, CliResult};
use crate::io;

/// Terrain tools.
#[derive(clap::Subcommand)]
pub enum TerrainCmd {
    /// Draw a random terrain (steps, stairs, pits or mixed), or the paper's Fig. 7 course, and
    /// write it as a terrain TOML file. Same seed and flags, same file.
    Random(RandomArgs),
}

/// Flags of `hopper terrain random`; unset ones take the generator's defaults.
#[derive(clap::Args)]
pub struct RandomArgs {
    /// Seed of the generator.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// steps, stairs, pits, mixed or paper-steps.
    #[arg(long, default_value = "mixed")]
    kind: String,
    /// Obstacles (a pit counts once) [default: 5].
    #[arg(long)]
    count: Option<usize>,
    /// Largest level change of one obstacle, m [default: 0.03].
    #[arg(long, value_name = "M")]
    max_height: Option<f64>,
    /// Shortest gap between edges, m [default: 0.3].
    #[arg(long, value_name = "M")]
    min_gap: Option<f64>,
    /// Longest gap between edges, m [default: 0.8].
    #[arg(long, value_name = "M")]
    max_gap: Option<f64>,
    /// Where the first edge is, m [default: 0.5].
    #[arg(long, value_name = "M")]
    start: Option<f64>,
    /// Step height of paper-steps, m; negative for down-steps [default: 0.02].
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    height: Option<f64>,
    /// Output file.
    #[arg(long, default_value = "terrain.toml")]
    out: PathBuf,
    /// Replace an --out file that is not a terrain (a robot or learner TOML, a document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// Runs a terrain tool.
pub fn run(cmd: TerrainCmd) -> CliResult<()> {
    let TerrainCmd::Random(a) = cmd;
    let kind = RandomKind::parse(&a.kind).map_err(|e| CliError::input(format!("--{e}")))?;
    let d = RandomTerrain::default();
    let spec = RandomTerrain {
        kind,
        count: a.count.unwrap_or(d.count),
        max_height: a.max_height.unwrap_or(d.max_height),
        min_gap: a.min_gap.unwrap_or(d.min_gap),
        max_gap: a.max_gap.unwrap_or(d.max_gap),
        start: a.start.unwrap_or(d.start),
        height: a.height.unwrap_or(d.height),
    };
    let _lock = io::prepare_out(&a.out, &[hopper_host::FileKind::Terrain], a.force)?;
    // Core errors name the setting as the flag spells it, less the dashes and with `_`.
    let terrain =
        spec.generate(a.seed).map_err(|e| CliError::input(format!("--{}", e.to_string().replacen('_', "-", 1))))?;
    io::write_atomic(&a.out, terrain.to_toml_string().as_bytes())?;
    eprintln!("wrote {}: {} ({} edges)", a.out.display(), terrain.name, terrain.edges.len());
    Ok(())
}
