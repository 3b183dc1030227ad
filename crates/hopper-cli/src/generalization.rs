//! `hopper study generalization`: the benchmark of docs/generalization.md. The plan, the
//! learning runs, the evaluation episodes and the document are
//! `hopper_core::generalization::study`'s; this maps the tasks over the pool.

use std::path::PathBuf;
use std::time::Instant;

use hopper_core::generalization::{GeneralizationDoc, Plan, PolicyFile, Protocol, Study, GENERALIZATION_SCHEMA};
use hopper_core::learn::LearnerConfig;
use hopper_core::policy::MpcSettings;
use hopper_core::{report, CoreError, Start};
use hopper_host::Progress;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::runner::{interrupt_flag, study_map};

/// Flags of `hopper study generalization`; the defaults are the protocol.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    robot: io::RobotFlags,
    /// Training terrains: generator seeds A:B, both included.
    #[arg(long, value_name = "A:B", default_value = "0:99")]
    train_seeds: String,
    /// Test terrains: generator seeds A:B, disjoint from the training seeds.
    #[arg(long, value_name = "A:B", default_value = "1000:1099")]
    test_seeds: String,
    /// Largest obstacle, m: seed s gets `mixed` obstacles up to (s mod 5 + 1)/5 of it.
    #[arg(long, value_name = "M", default_value_t = 0.05, allow_negative_numbers = true)]
    max_height: f64,
    /// Motor cycles per episode (every learner's max_cycles); `--max-steps` is its old name.
    #[arg(long, alias = "max-steps", value_name = "N", default_value_t = 50)]
    max_cycles: usize,
    /// Learning runs of the flat-trained open-loop learner and of the feedback learner.
    #[arg(long, value_name = "N", default_value_t = 10)]
    runs: usize,
    /// Episodes per open-loop run (flat-trained and re-trained; the paper's 100).
    #[arg(long, value_name = "N", default_value_t = 100)]
    episodes: usize,
    /// Episodes per feedback run.
    #[arg(long, value_name = "N", default_value_t = 2000)]
    fb_episodes: usize,
    /// Feedback learner settings (TOML, as for `hopper optimize --policy feedback`: [[bins]]
    /// and the learner's parameters; max_cycles is --max-cycles).
    #[arg(long, value_name = "learn.toml")]
    config: Option<PathBuf>,
    /// How many test terrains (the first ones) the open-loop learner is re-trained on.
    #[arg(long, value_name = "N", default_value_t = 100)]
    retrain_terrains: usize,
    /// A policy file to add as a row, [NAME=]FILE (any kind `hopper simulate --policy` reads:
    /// linear, campaign, hopper.mlp/3, /2 or /1); the row is NAME, or the file's stem. Repeatable;
    /// `--linear` is the same flag.
    #[arg(long, alias = "linear", value_name = "[NAME=]FILE")]
    policy: Vec<String>,
    /// A policy file to add as a row played under the controller's shield, [NAME=]FILE (as
    /// --policy): it plays the file's frequency unless the controller's lookahead finds no way
    /// on after it, then the nearest that has one; the row reports the controller's work.
    /// Repeatable; not with --no-mpc.
    #[arg(long, value_name = "[NAME=]FILE")]
    shielded: Vec<String>,
    /// The model-predictive controller's settings (TOML, as MpcSettings; default: depth 3, expand 4).
    #[arg(long, value_name = "mpc.toml")]
    mpc: Option<PathBuf>,
    /// Leave out the model-predictive controller (the slowest method), and with it the shares.
    #[arg(long, alias = "no-upper-bound")]
    no_mpc: bool,
    /// A previous document of this study (same protocol, robot, learner and course, checked by
    /// its digest): its learnt rows, its controller row (same settings) and the rows of the
    /// same policy files are copied, not recomputed.
    #[arg(long, value_name = "PREV.json")]
    reuse: Option<PathBuf>,
    /// Campaign seed of every learner.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output file (hopper.generalization/5).
    #[arg(long, default_value = "generalization.json")]
    out: PathBuf,
    /// Replace an --out file of another kind than this command writes (another document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// `A:B` seeds of `flag`.
pub(crate) fn seed_range(flag: &str, text: &str) -> CliResult<[u64; 2]> {
    let bad = |why: &str| CliError::input(format!("{flag} {text:?}: {why}"));
    let (a, b) = text.split_once(':').ok_or_else(|| bad("expected A:B"))?;
    let seed = |s: &str| s.trim().parse::<u64>().map_err(|_| bad(&format!("{s:?} is not a seed")));
    Ok([seed(a)?, seed(b)?])
}

/// A protocol or learner error as the flag that set it: `runs = 0: …` → `--runs 0: …`.
pub(crate) fn as_flag(e: CoreError) -> CliError {
    let text = e.to_string();
    match text.split_once(" = ") {
        Some((field, rest)) if !field.contains(' ') => {
            let flag = match field {
                "feedback_episodes" => "fb-episodes".to_string(),
                f => f.replace('_', "-"),
            };
            CliError::input(format!("--{flag} {rest}"))
        }
        _ => CliError::input(text),
    }
}

/// The study the flags ask for (every file read, nothing run).
fn study(a: &Args) -> CliResult<Study> {
    let protocol = Protocol {
        train_seeds: seed_range("--train-seeds", &a.train_seeds)?,
        test_seeds: seed_range("--test-seeds", &a.test_seeds)?,
        max_height: a.max_height,
        max_cycles: a.max_cycles,
        start: Start::default(),
        runs: a.runs,
        episodes: a.episodes,
        feedback_episodes: a.fb_episodes,
        retrain_terrains: a.retrain_terrains,
        seed: a.seed,
        ..Protocol::default()
    };
    protocol.validate().map_err(as_flag)?;
    let toml_of = |flag: &str, path: &PathBuf| -> CliResult<String> { io::read_text(flag, path) };
    let named = |flag: &str, path: &PathBuf, e: CoreError| CliError::input(format!("{flag} {}: {e}", path.display()));
    let mut s = Study::new(protocol, a.robot.load()?);
    if let Some(path) = &a.config {
        s.learner = hopper_core::error::parse_toml::<LearnerConfig>("learner", &toml_of("--config", path)?)
            .map_err(|e| named("--config", path, e))?;
        s.learner.validate().map_err(|e| named("--config", path, e.into()))?;
    }
    s.controller = match (&a.mpc, a.no_mpc) {
        (_, true) => None,
        (None, false) => Some(MpcSettings::default()),
        (Some(path), false) => {
            let settings: MpcSettings =
                hopper_core::error::parse_toml("mpc", &toml_of("--mpc", path)?).map_err(|e| named("--mpc", path, e))?;
            settings.validate().map_err(|e| named("--mpc", path, e))?;
            Some(settings)
        }
    };
    let files =
        a.policy.iter().map(|f| ("--policy", f, false)).chain(a.shielded.iter().map(|f| ("--shielded", f, true)));
    for (option, flag, shielded) in files {
        let (name, path) = match flag.split_once('=') {
            Some((name, path)) => (name.to_string(), PathBuf::from(path)),
            None => {
                let path = PathBuf::from(flag);
                (path.file_stem().map_or_else(|| flag.clone(), |s| s.to_string_lossy().into_owned()), path)
            }
        };
        if shielded && a.no_mpc {
            return Err(CliError::input(format!("--shielded {flag}: needs the controller; drop --no-mpc")));
        }
        s.policies.push(PolicyFile { shielded, ..PolicyFile::new(name, io::read_text(option, &path)?) });
    }
    if let Some(path) = &a.reuse {
        let text = io::read_text("--reuse", path)?;
        s.reuse = Some(GeneralizationDoc::read(&text).map_err(|e| named("--reuse", path, e))?);
    }
    Ok(s)
}

/// Said when Ctrl-C stops the study.
const INTERRUPTED: &str = "interrupted: no study file written (rerun it)";

/// Runs `hopper study generalization`.
pub fn run(a: Args) -> CliResult<()> {
    let t0 = Instant::now();
    if let Some(n) = a.jobs {
        io::check_jobs(n)?;
    }
    let _lock = io::prepare_out(&a.out, &[hopper_host::FileKind::document(GENERALIZATION_SCHEMA)], a.force)?;
    let plan = Plan::new(study(&a)?).map_err(as_flag)?;
    let (pool, interrupted) = (io::thread_pool(a.jobs)?, interrupt_flag());
    let progress = Progress::new("generalization: training", plan.training_episodes());
    let training = plan.training()?;
    let trained = study_map(&pool, plan.tasks(), &interrupted, &progress, INTERRUPTED, |t, cancelled| {
        training.run_task(t, &|| progress.tick(), cancelled)
    })?;
    let train_secs = t0.elapsed().as_secs_f64();
    let evaluation = plan.evaluation(&trained)?;
    let progress = Progress::with_unit("generalization: evaluation", evaluation.tasks().len() as u64, "episodes");
    let played = study_map(&pool, evaluation.tasks(), &interrupted, &progress, INTERRUPTED, |t, cancelled| {
        let r = evaluation.run_task(t, cancelled);
        progress.tick();
        r
    })?;
    let doc = evaluation.assemble(&played);
    io::write_atomic(&a.out, report::to_json(&doc).as_bytes())?;
    println!(
        "wrote {}: {} methods on {} test terrains, {} starts and {} course heights in {:.1} s (training {:.1} s, evaluation {} episodes)",
        a.out.display(),
        doc.methods.len(),
        doc.test_terrains.len(),
        doc.protocol.starts().len(),
        doc.course_heights_m.len(),
        t0.elapsed().as_secs_f64(),
        train_secs,
        evaluation.tasks().len(),
    );
    print_rows(&doc);
    Ok(())
}

/// One line per method: up to 3 cm, the perturbed starts, the course, and its share of the controller.
fn print_rows(doc: &GeneralizationDoc) {
    let pct = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.0}%", 100.0 * v));
    for m in &doc.methods {
        let pooled = m.bin("0–3").map_or("no terrain up to 3 cm".to_string(), |s| {
            format!("median {} / mean {:.1} steps, {:.2} m", s.median_cycles, s.mean_cycles, s.mean_distance)
        });
        let starts = m
            .start_stats
            .as_ref()
            .map_or(String::new(), |s| format!("; starts median {} / mean {:.1}", s.median_cycles, s.mean_cycles));
        let course: Vec<String> = m
            .course
            .iter()
            .map(|c| format!("{:.0} cm {}{}", 100.0 * c.height_m, c.score.cycles, if c.cleared { "✓" } else { "" }))
            .collect();
        let share = m.share_of_controller.as_ref().map_or(String::new(), |s| {
            let b = s.bins.iter().find(|b| b.cm == "0–3").map(|b| &b.share);
            format!(
                "; of the controller: ≤3 cm {} steps {} distance, starts {} steps",
                pct(b.and_then(|b| b.cycles)),
                pct(b.and_then(|b| b.distance)),
                pct(s.starts.as_ref().and_then(|b| b.cycles))
            )
        });
        println!(
            "  {} ({} training episodes): up to 3 cm {pooled}{starts}; course {}{share}",
            m.name,
            m.training_episodes,
            course.join(" ")
        );
    }
}
