//! `hopper simulate`: one run of a frequency policy.

use std::path::{Path, PathBuf};

use hopper_core::campaign::PolicySpec;
use hopper_core::error::parse_toml;
use hopper_core::policy::{self, Adaptive, ModelPredictive, MpcSettings, OpenLoop, Policy, Recorded, Shielded};
use hopper_core::report::{self, sim_document};
use hopper_core::sim::{check_policy, Until};
use hopper_core::{CoreError, Robot, RobotParams, SimOptions, SimResult, Terrain};

use hopper_host::FileKind;

use crate::error::{CliError, CliResult};
use crate::{io, ranges};

/// Flags of `hopper simulate`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: io::RobotFlags,
    /// Terrain (TOML with [[edge]] tables); flat ground if omitted (with --policy: the
    /// campaign's terrain).
    #[arg(long, value_name = "T.toml")]
    terrain: Option<PathBuf>,
    /// One hip frequency for every cycle, Hz (with --cycles).
    #[arg(long, value_name = "HZ", conflicts_with = "omegas", requires = "cycles", allow_negative_numbers = true)]
    omega: Option<f64>,
    /// Number of motor cycles at --omega, or of the controller's (--mpc; default 50).
    #[arg(long, value_name = "N", conflicts_with = "policy")]
    cycles: Option<usize>,
    /// One frequency per cycle, Hz: a comma list or start:stop:step.
    #[arg(long, value_name = "LIST", conflicts_with = "policy", allow_hyphen_values = true)]
    omegas: Option<String>,
    /// Replay the best policy of a campaign file: FILE (the campaign's best run) or FILE#RUN,
    /// on the campaign's robot, terrain and start unless flags say otherwise. A feedback
    /// campaign's table is played greedily (the run whose greedy replay went farthest), reading
    /// the state each cycle, so it runs on any --terrain and start; so does a hopper.linear/3
    /// file (a linear policy of the observation, scripts/train_linear_cmaes.py).
    #[arg(long, value_name = "FILE[#RUN]", conflicts_with_all = ["omega", "omegas"])]
    policy: Option<String>,
    /// Play the model-predictive controller (docs/generalization.md): each cycle it simulates
    /// its own model a few cycles ahead from the state it observes. Settings from MPC.toml
    /// (actions_hz, depth, expand, rtol, preview_m, reuse, [noise], [filter]); the defaults without one.
    #[arg(
        long,
        value_name = "MPC.toml",
        num_args = 0..=1,
        default_missing_value = "",
        conflicts_with_all = ["omega", "omegas", "policy"]
    )]
    mpc: Option<String>,
    /// Play --policy (or --omega, --omegas) under the model-predictive controller's shield
    /// (docs/generalization.md): its frequency unless the controller's lookahead finds no way on
    /// after it, then the nearest of the controller's actions that has one. Settings from
    /// MPC.toml as for --mpc; the document's `shield` says where it overrode the policy and what
    /// judging cost.
    #[arg(long, value_name = "MPC.toml", num_args = 0..=1, default_missing_value = "", conflicts_with = "mpc")]
    shield: Option<String>,
    /// The robot the controller of --mpc or --shield plans with (robot TOML over the default
    /// preset, or its own `preset`); default: the simulated robot.
    #[arg(long, value_name = "R.toml")]
    mpc_robot: Option<PathBuf>,
    /// Threads that simulate each decision's independent lookahead branches of --mpc or
    /// --shield (default: one per core); the choices, work counts and output do not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// The controller's model adapts (docs/robustness.md): before each cycle it re-fits
    /// friction, the hip's gains and delay and a mass scale to the last cycles it observed,
    /// planning over an ensemble of robots until the fit is confident. Settings from
    /// adapt.toml (parameters, window, min_cycles, iterations, prior_weight, restarts,
    /// restart_above, [ensemble], [observation_noise]).
    #[arg(long, value_name = "adapt.toml", num_args = 0..=1, default_missing_value = "", requires = "mpc")]
    adapt: Option<String>,
    /// Foot clearance above the ground at the start apex, m (default 0.03).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    y0: Option<f64>,
    /// Horizontal speed at the start, m/s (default 0).
    #[arg(long, value_name = "M/S", allow_negative_numbers = true)]
    xdot: Option<f64>,
    /// Trajectory sample rate, Hz.
    #[arg(long, default_value_t = 500.0, value_name = "HZ", allow_negative_numbers = true)]
    sample_rate: f64,
    /// Output file: .json (the hopper.sim/2 document) or .csv (the trajectory).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Replace an --out file of another kind than this command writes (another document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// The frequencies given by --omega/--cycles or --omegas.
fn frequencies(a: &Args) -> CliResult<Vec<f64>> {
    match (&a.omegas, a.omega, a.cycles) {
        (Some(list), _, _) => {
            let omegas = ranges::parse_values("--omegas", list)?;
            io::flag_check("--omegas", check_policy(&omegas))?;
            Ok(omegas)
        }
        (None, Some(w), Some(n)) => {
            if n == 0 || n > 100_000 {
                return Err(CliError::input(format!("--cycles {n}: must be in 1..=100000")));
            }
            io::flag_check("--omega", check_policy(&[w]))?;
            Ok(vec![w; n])
        }
        _ => Err(CliError::input("give --omega HZ --cycles N, --omegas LIST, --policy FILE or --mpc")),
    }
}

/// The settings of `flag` (`--mpc` or `--shield`) from `value` (an MPC.toml, or empty for the
/// defaults), and the robot it plans with: `--mpc-robot`, else `plant`.
fn planner(a: &Args, flag: &str, value: &str, plant: &RobotParams) -> CliResult<(MpcSettings, RobotParams)> {
    let settings = match value {
        "" => MpcSettings::default(),
        f => parse_toml::<MpcSettings>("mpc", &io::read_text(flag, Path::new(f))?)
            .map_err(|e| CliError::input(format!("{flag} {f}: {e}")))?,
    };
    let model = match &a.mpc_robot {
        Some(p) => RobotParams::from_toml_over(None, &io::read_text("--mpc-robot", p)?)
            .map_err(|e| CliError::input(format!("--mpc-robot {}: {e}", p.display())))?,
        None => plant.clone(),
    };
    Ok((settings, model))
}

/// The shield of `--shield [MPC.toml]` over `terrain`, planning with `--mpc-robot` (else
/// `plant`), its branches on `--jobs` threads; `None` without the flag.
fn shield(a: &Args, plant: &RobotParams, terrain: &Terrain) -> CliResult<Option<ModelPredictive>> {
    let Some(value) = a.shield.as_deref() else { return Ok(None) };
    let (settings, model) = planner(a, "--shield", value, plant)?;
    let name = if value.is_empty() { "(defaults)" } else { value };
    let mut mpc = ModelPredictive::new(settings, model, terrain.clone())
        .map_err(|e| CliError::input(format!("--shield {name}: {e}")))?;
    mpc.set_lookahead_map(Some(std::sync::Arc::new(hopper_host::PoolLookahead(io::thread_pool(a.jobs)?))));
    Ok(Some(mpc))
}

/// The controller of `--mpc [MPC.toml]` planning with `--mpc-robot` (else `plant`) over
/// `terrain`, adapting with `--adapt`, and its cycle count (`--cycles`, default 50).
fn controller(a: &Args, plant: &RobotParams, terrain: &Terrain) -> CliResult<(Controller, usize)> {
    let file = a.mpc.as_deref().filter(|f| !f.is_empty());
    let (settings, model) = planner(a, "--mpc", file.unwrap_or(""), plant)?;
    let bad = |e: CoreError| CliError::input(format!("--mpc {}: {e}", file.unwrap_or("(defaults)")));
    let mpc = match &a.adapt {
        Some(f) => Controller::Adaptive(Box::new(
            Adaptive::new(settings, io::adapt_settings(f)?, model, terrain.clone()).map_err(bad)?,
        )),
        None => Controller::Fixed(Box::new(ModelPredictive::new(settings, model, terrain.clone()).map_err(bad)?)),
    };
    let cycles = a.cycles.unwrap_or(50);
    if cycles == 0 || cycles > 100_000 {
        return Err(CliError::input(format!("--cycles {cycles}: must be in 1..=100000")));
    }
    Ok((mpc, cycles))
}

/// The controller of `--mpc`: fixed-model, or adapting (`--adapt`).
enum Controller {
    Fixed(Box<ModelPredictive>),
    Adaptive(Box<Adaptive>),
}

impl Controller {
    fn policy(&mut self) -> &mut dyn Policy {
        match self {
            Controller::Fixed(c) => c.as_mut(),
            Controller::Adaptive(c) => c.as_mut(),
        }
    }

    fn planner_mut(&mut self) -> &mut ModelPredictive {
        match self {
            Controller::Fixed(c) => c,
            Controller::Adaptive(c) => c.planner_mut(),
        }
    }

    fn planner(&self) -> &ModelPredictive {
        match self {
            Controller::Fixed(c) => c,
            Controller::Adaptive(c) => c.planner(),
        }
    }
}

/// The policy of `FILE` or `FILE#RUN` ([`policy::load`]: a `hopper.campaign/1` or
/// `hopper.linear/3` file), and where it was recorded.
fn file_policy(spec: &str) -> CliResult<(Box<dyn Policy>, Recorded)> {
    let bad = |e: CoreError| CliError::input(format!("--policy {spec}: {e}"));
    let PolicySpec { file, run } = PolicySpec::parse(spec).map_err(bad)?;
    let text = io::read_text("--policy", std::path::Path::new(&file))?;
    let loaded = policy::load(&text, run).map_err(bad)?;
    Ok((loaded.policy, loaded.recorded))
}

/// Runs `hopper simulate`.
pub fn run(a: Args) -> CliResult<()> {
    if a.cycles.is_some() && a.omega.is_none() && a.mpc.is_none() {
        return Err(CliError::input("--cycles: counts the cycles of --omega or --mpc; give one of them"));
    }
    if a.mpc.is_none() && a.shield.is_none() {
        for (flag, given) in [("--mpc-robot", a.mpc_robot.is_some()), ("--jobs", a.jobs.is_some())] {
            if given {
                return Err(CliError::input(format!("{flag}: sets the controller of --mpc or --shield; give one")));
            }
        }
    }
    if let Some(n) = a.jobs {
        io::check_jobs(n)?;
    }
    if a.mpc.is_some() {
        return run_controller(a);
    }
    let (policy, recorded) = match &a.policy {
        Some(spec) => {
            let (policy, recorded) = file_policy(spec)?;
            (policy, Some(recorded))
        }
        None => (Box::new(OpenLoop::new(frequencies(&a)?)?) as Box<dyn Policy>, None),
    };
    // A replay runs where the policy was recorded, unless a flag says otherwise.
    let params = match &recorded {
        Some(c) if !a.robot.given() => c.robot.clone(),
        _ => a.robot.load()?,
    };
    let terrain = match (&recorded, &a.terrain) {
        (Some(c), None) => c.terrain.clone(),
        _ => io::load_terrain(a.terrain.as_deref())?,
    };
    let base = recorded.as_ref().map(|c| c.start).unwrap_or_default();
    let start = io::start(a.y0.unwrap_or(base.y0), a.xdot.unwrap_or(base.xdot0))?;
    let (format, _lock) = out_format(&a)?;
    let (mut alone, mut shielded) = match shield(&a, &params, &terrain)? {
        Some(mpc) => (None, Some(Shielded::new(policy, mpc))),
        None => (Some(policy), None),
    };
    let policy: &mut dyn Policy = match (&mut alone, &mut shielded) {
        (Some(p), _) => p.as_mut(),
        (None, Some(s)) => s,
        (None, None) => unreachable!("the policy is played alone or shielded"),
    };
    let robot = Robot::new(params)?;
    let opts = SimOptions { sample_rate_hz: Some(a.sample_rate), record_events: true, until: Until::AllCycles };
    // An open-loop policy's records are sized up front; one that reads the state plays as
    // many cycles as it holds (every policy a file holds has its own length).
    // A request too long or too large is refused naming its size; a bad rate names the flag.
    opts.validate(policy.frequencies().unwrap_or(&[])).map_err(|e| match e {
        CoreError::TooLarge { .. } => CliError::input(e),
        e => CliError::input(format!("--sample-rate: {e}")),
    })?;
    let result = policy::play(policy, &robot, &terrain, &start, &opts, usize::MAX)?;
    let omegas = match policy.frequencies() {
        Some(omegas) => omegas.to_vec(),
        None => result.cycles.iter().map(|c| c.omega_hz).collect(),
    };
    // The cycles the policy allowed: its frequencies, or the most a file's policy plays.
    let allowed = policy.frequencies().map(<[f64]>::len).or(policy.max_cycles()).unwrap_or(omegas.len());
    let record = shielded.as_ref().map(Shielded::record);
    if let Some(r) = &record {
        let c = &r.controller;
        println!(
            "shield: overrode {} of {} cycles; {:.1} cycles and {:.0} RHS evaluations of lookahead a decision",
            r.overridden.len(),
            c.decisions,
            c.work.cycles_simulated as f64 / c.decisions.max(1) as f64,
            c.work.rhs_evals as f64 / c.decisions.max(1) as f64
        );
    }
    let doc = || {
        let mut doc = sim_document(robot.params(), &terrain, &start, &omegas, &result);
        if let Some(r) = &record {
            doc["shield"] = serde_json::to_value(r).expect("a shield record is plain data");
        }
        doc
    };
    write_and_report(&a, format, doc, &result, allowed)
}

/// Runs `hopper simulate --mpc`: the controller played on the simulated robot.
fn run_controller(a: Args) -> CliResult<()> {
    let robot = Robot::new(a.robot.load()?)?;
    let terrain = io::load_terrain(a.terrain.as_deref())?;
    let start = io::start(a.y0.unwrap_or(0.03), a.xdot.unwrap_or(0.0))?;
    let (format, _lock) = out_format(&a)?;
    let (mut mpc, cycles) = controller(&a, robot.params(), &terrain)?;
    mpc.planner_mut()
        .set_lookahead_map(Some(std::sync::Arc::new(hopper_host::PoolLookahead(io::thread_pool(a.jobs)?))));
    let opts = SimOptions { sample_rate_hz: Some(a.sample_rate), record_events: true, until: Until::AllCycles };
    io::flag_check("--sample-rate", opts.validate(&vec![1.0; cycles]))?;
    let result = policy::play(mpc.policy(), &robot, &terrain, &start, &opts, cycles)?;
    let omegas: Vec<f64> = result.cycles.iter().map(|c| c.omega_hz).collect();
    let record = mpc.planner().record();
    let adapted = match &mpc {
        Controller::Adaptive(c) => {
            let r = c.record();
            let est: Vec<String> = r.parameters.iter().zip(&r.estimate).map(|(p, v)| format!("{p} {v:.4}")).collect();
            let sv = r.fits.last().map_or(String::new(), |f| {
                let v: Vec<String> = f.singular_values.iter().map(|v| format!("{v:.3}")).collect();
                format!("; last fit's singular values {}", v.join(", "))
            });
            let by: Vec<String> = r.ensemble_cycles.iter().map(|c| c.to_string()).collect();
            println!(
                "adapted: {} fits, estimate {}{sv}; the ensemble chose cycle(s) [{}]",
                r.fits.len(),
                est.join(", "),
                by.join(", ")
            );
            Some(r)
        }
        Controller::Fixed(_) => None,
    };
    let per = |x: u64| x as f64 / record.decisions.max(1) as f64;
    println!(
        "controller: {} decisions, {:.1} cycles and {:.0} RHS evaluations of lookahead a decision",
        record.decisions,
        per(record.work.cycles_simulated),
        per(record.work.rhs_evals)
    );
    let doc = || {
        let mut doc = sim_document(robot.params(), &terrain, &start, &omegas, &result);
        doc["controller"] = serde_json::to_value(&record).expect("a controller record is plain data");
        if let Some(r) = &adapted {
            doc["controller"]["adaptation"] = serde_json::to_value(r).expect("an adaptation record is plain data");
        }
        doc
    };
    write_and_report(&a, format, doc, &result, cycles)
}

/// How `--out` is written: JSON (the document) or CSV (the trajectory); `None` without one.
#[derive(Clone, Copy)]
enum Format {
    Json,
    Csv,
}

/// The format of `--out`, checked writable before any work and locked for this writer (the
/// lock goes with the guard; a file of another kind is replaced only with `--force`).
fn out_format(a: &Args) -> CliResult<(Option<Format>, Option<hopper_host::OutputLock>)> {
    let Some(p) = &a.out else { return Ok((None, None)) };
    let (format, kind) = match p.extension().and_then(|e| e.to_str()) {
        Some("json") => (Format::Json, FileKind::document(report::SIM_SCHEMA)),
        Some("csv") => (Format::Csv, FileKind::TrajectoryCsv),
        _ => return Err(CliError::input(format!("--out {}: the name must end in .json or .csv", p.display()))),
    };
    Ok((Some(format), Some(io::prepare_out(p, &[kind], a.force)?)))
}

/// Writes `--out` and prints the one-line summary of `result` (of `allowed` cycles).
/// The document is built only for a JSON `--out`.
fn write_and_report(
    a: &Args,
    format: Option<Format>,
    doc: impl FnOnce() -> serde_json::Value,
    result: &SimResult,
    allowed: usize,
) -> CliResult<()> {
    let o = &result.outcome;
    match (format, &a.out) {
        (Some(Format::Json), Some(path)) => io::write_atomic(path, report::to_json(&doc()).as_bytes())?,
        (Some(Format::Csv), Some(path)) => {
            let csv = report::trajectory_csv(result).expect("a sample rate was given");
            io::write_atomic(path, csv.as_bytes())?;
        }
        _ => {}
    }
    println!(
        "{}: {} of {} cycles, distance {:.3} m in {:.3} s ({:.3} m/s); {} RHS evaluations, {} steps ({} rejected){}",
        o.status,
        o.cycles_completed,
        allowed,
        o.distance,
        o.duration,
        o.speed,
        result.counters.rhs_evals,
        result.counters.accepted,
        result.counters.rejected,
        a.out.as_ref().map(|p| format!("; wrote {}", p.display())).unwrap_or_default()
    );
    Ok(())
}
