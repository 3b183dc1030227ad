//! `hopper return-map`, `hopper sweep`, `hopper fixed-points`: the body-dynamics analyses of the
//! paper's §III, run in parallel over their grids.

use std::path::PathBuf;
use std::time::Instant;

use hopper_core::analysis::{best_fixed, fixed_points, return_map_point, sweep_point, ReturnOutcome};
use hopper_core::report;
use hopper_core::sim::{check_policy, Status};
use hopper_core::Robot;
use hopper_host::Progress;

use crate::error::{CliError, CliResult};
use crate::runner::par_map;
use crate::{io, ranges};

/// The robot flags every analysis takes.
#[derive(clap::Args)]
pub struct RobotArgs {
    #[command(flatten)]
    robot: io::RobotFlags,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output file (JSON).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Replace an --out file of another kind than this command writes (another document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

impl RobotArgs {
    /// The robot, and `--out` prepared for a document of schema `tag` ([`io::prepare_out`]).
    fn robot(&self, tag: &str) -> CliResult<(Robot, hopper_host::OutputLock)> {
        let lock = io::prepare_out(&self.out, &[hopper_host::FileKind::document(tag)], self.force)?;
        Ok((Robot::new(self.robot.load()?)?, lock))
    }
}

/// Flags of `hopper return-map`.
#[derive(clap::Args)]
pub struct ReturnMapArgs {
    #[command(flatten)]
    common: RobotArgs,
    /// Start apex heights (foot clearance), m: start:stop:step or a list.
    #[arg(long, default_value = "0.01:0.10:0.0025", allow_hyphen_values = true)]
    y0: String,
    /// Start horizontal speeds, m/s.
    #[arg(long, default_value = "0,0.2,0.4", allow_hyphen_values = true)]
    xdot: String,
    /// Hip frequencies, Hz.
    #[arg(long, default_value = "1.5:3.5:0.05", allow_hyphen_values = true)]
    omega: String,
}

/// The frequencies of `--omega`, each checked; the error names the flag.
fn frequencies(text: &str) -> CliResult<Vec<f64>> {
    let omegas = ranges::parse_values("--omega", text)?;
    io::flag_check("--omega", check_policy(&omegas))?;
    Ok(omegas)
}

/// The start heights of `--y0` and speeds of `--xdot`, each checked; the error names the flag.
fn starts(y0: &str, xdot: &str) -> CliResult<(Vec<f64>, Vec<f64>)> {
    let (ys, xs) = (ranges::parse_values("--y0", y0)?, ranges::parse_values("--xdot", xdot)?);
    for &y in &ys {
        io::start(y, 0.0)?;
    }
    for &x in &xs {
        io::start(ys[0], x)?;
    }
    Ok((ys, xs))
}

/// Runs `hopper return-map`.
pub fn return_map(a: ReturnMapArgs) -> CliResult<()> {
    let (y0s, xds) = starts(&a.y0, &a.xdot)?;
    let omegas = frequencies(&a.omega)?;
    let grid = report::return_map_grid(&y0s, &xds, &omegas)?;
    let (robot, _lock) = a.common.robot(report::RETURN_MAP_SCHEMA)?;
    // Check the first point's values before spending time on the rest.
    return_map_point(&robot, grid[0].0, grid[0].1, grid[0].2)?;
    let progress = Progress::with_unit("return-map", grid.len() as u64, "cycles");
    let t0 = Instant::now();
    let rows = par_map(a.common.jobs, &grid, &progress, |&(y, x, w)| return_map_point(&robot, y, x, w))?;
    let ok = rows.iter().filter(|r| r.outcome == ReturnOutcome::Ok).count();
    let doc = report::return_map_document(robot.params(), &y0s, &xds, &omegas, &rows);
    io::write_atomic(&a.common.out, report::to_json(&doc).as_bytes())?;
    println!(
        "wrote {}: {} cycles ({} reached the next apex) in {:.2} s",
        a.common.out.display(),
        rows.len(),
        ok,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Flags of `hopper sweep`.
#[derive(clap::Args)]
pub struct SweepArgs {
    #[command(flatten)]
    common: RobotArgs,
    /// Terrain (TOML); flat ground if omitted.
    #[arg(long, value_name = "T.toml")]
    terrain: Option<PathBuf>,
    /// Hip frequencies, Hz.
    #[arg(long, default_value = "1.5:3.5:0.05", allow_hyphen_values = true)]
    omega: String,
    /// Cycles per frequency.
    #[arg(long, default_value_t = 50)]
    cycles: usize,
    /// Foot clearance at the start apex, m.
    #[arg(long, default_value_t = 0.03, allow_negative_numbers = true)]
    y0: f64,
    /// Horizontal speed at the start, m/s.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    xdot: f64,
}

/// Runs `hopper sweep`.
pub fn sweep(a: SweepArgs) -> CliResult<()> {
    let omegas = frequencies(&a.omega)?;
    let start = io::start(a.y0, a.xdot)?;
    if a.cycles == 0 || a.cycles > 100_000 {
        return Err(CliError::input(format!("--cycles {}: must be in 1..=100000", a.cycles)));
    }
    hopper_core::limits::check_sweep(omegas.len(), a.cycles)?;
    let (robot, _lock) = a.common.robot(report::SWEEP_SCHEMA)?;
    let terrain = io::load_terrain(a.terrain.as_deref())?;
    sweep_point(&robot, &terrain, &start, omegas[0], 1)?;
    let progress = Progress::with_unit("sweep", omegas.len() as u64, "frequencies");
    let rows = par_map(a.common.jobs, &omegas, &progress, |&w| sweep_point(&robot, &terrain, &start, w, a.cycles))?;
    let best = best_fixed(&rows);
    let doc = report::sweep_document(robot.params(), &terrain, &start, a.cycles, &rows);
    io::write_atomic(&a.common.out, report::to_json(&doc).as_bytes())?;
    let completed = rows.iter().filter(|r| r.status == Status::Completed).count();
    let forward = rows.iter().filter(|r| r.status == Status::Completed && r.distance > 0.0).count();
    print!(
        "wrote {}: {completed} of {} frequencies complete {} cycles ({forward} forward)",
        a.common.out.display(),
        rows.len(),
        a.cycles
    );
    match best {
        Some(b) => println!("; best fixed {} Hz at {:.3} m/s", b.omega, b.speed),
        None => println!("; none hops forward for all cycles"),
    }
    Ok(())
}

/// Flags of `hopper fixed-points`.
#[derive(clap::Args)]
pub struct FixedPointArgs {
    #[command(flatten)]
    common: RobotArgs,
    /// Hip frequencies, Hz.
    #[arg(long, default_value = "1.5:3.5:0.1", allow_hyphen_values = true)]
    omega: String,
    /// Newton starts: apex heights, m.
    #[arg(long, default_value = "0.02:0.08:0.02", allow_hyphen_values = true)]
    y0: String,
    /// Newton starts: horizontal speeds, m/s.
    #[arg(long, default_value = "0,0.3,0.6", allow_hyphen_values = true)]
    xdot: String,
}

/// Runs `hopper fixed-points`.
pub fn fixed(a: FixedPointArgs) -> CliResult<()> {
    let omegas = frequencies(&a.omega)?;
    let (ys, xs) = starts(&a.y0, &a.xdot)?;
    let starts = report::fixed_point_starts(&ys, &xs, omegas.len())?;
    let (robot, _lock) = a.common.robot(report::FIXED_POINTS_SCHEMA)?;
    return_map_point(&robot, ys[0], xs[0], omegas[0])?;
    let progress = Progress::with_unit("fixed-points", omegas.len() as u64, "frequencies");
    let per_omega = par_map(a.common.jobs, &omegas, &progress, |&w| fixed_points(&robot, w, &starts))?;
    let rows: Vec<_> = per_omega.into_iter().flatten().collect();
    let doc = report::fixed_points_document(robot.params(), &starts, &rows);
    io::write_atomic(&a.common.out, report::to_json(&doc).as_bytes())?;
    let stable = rows.iter().filter(|r| r.stable).count();
    println!(
        "wrote {}: {} fixed points over {} frequencies, {stable} stable",
        a.common.out.display(),
        rows.len(),
        omegas.len()
    );
    Ok(())
}
