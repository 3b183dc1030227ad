//! `hopper study generalization`: the benchmark of docs/generalization.md. Every learning run
//! of every method shares one pool, then every evaluation episode does; the document is
//! `hopper_core::generalization`'s.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use hopper_core::campaign::{CampaignConfig, CampaignDoc, PolicyKind, RunResult};
use hopper_core::generalization::{GeneralizationDoc, Method, MethodWork, Protocol, Score, TestTerrain};
use hopper_core::learn::LearnerConfig;
use hopper_core::policy::{self, DecisionWork, Greedy, ModelPredictive, MpcSettings, OpenLoop, Policy};
use hopper_core::{report, simulate, CoreError, Robot, SimOptions, SimResult, Start, Terrain};
use hopper_host::Progress;
use rayon::prelude::*;

use crate::error::{CliError, CliResult};
use crate::io;
use crate::runner::{interrupt_flag, run_jobs, Job};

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
    /// Motor cycles per episode (every learner's max_steps).
    #[arg(long, value_name = "N", default_value_t = 50)]
    max_steps: usize,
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
    /// and the learner's parameters; max_steps is --max-steps).
    #[arg(long, value_name = "learn.toml")]
    config: Option<PathBuf>,
    /// How many test terrains (the first ones) the open-loop learner is re-trained on.
    #[arg(long, value_name = "N", default_value_t = 100)]
    retrain_terrains: usize,
    /// A policy file to add as a row, [NAME=]FILE (any kind `hopper simulate --policy` reads:
    /// linear, campaign, hopper.mlp/1); the row is NAME, or the file's stem. Repeatable;
    /// `--linear` is the same flag.
    #[arg(long, alias = "linear", value_name = "[NAME=]FILE")]
    policy: Vec<String>,
    /// Leave out the model-predictive upper bound (the slowest method).
    #[arg(long)]
    no_upper_bound: bool,
    /// Campaign seed of every learner.
    #[arg(long, value_name = "S", default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output file (hopper.generalization/3).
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

/// The methods' policies once trained.
struct Trained {
    fixed_hz: f64,
    fixed_cost: u64,
    flat_best: Vec<f64>,
    feedback: hopper_core::feedback::FeedbackLearner,
    retrained: Vec<Score>,
}

/// Plays one evaluation episode of a method, on a terrain from a start: the result, and the
/// work its decisions took.
type Player<'a> = Box<dyn Fn(&Terrain, &Start) -> Result<(SimResult, DecisionWork), CoreError> + Sync + 'a>;

/// The player of `policy` on `robot`, at most `max_cycles` cycles (fewer where the policy holds
/// fewer); each episode plays a fresh copy.
fn player<'a, P: Policy + Clone + Sync + 'a>(policy: P, robot: &'a Robot, max_cycles: usize) -> Player<'a> {
    Box::new(move |terrain, start| {
        let mut p = policy.clone();
        let result = policy::play(&mut p, robot, terrain, start, &SimOptions::default(), max_cycles)?;
        Ok((result, p.work()))
    })
}

/// The player of the model-predictive controller of `settings`, planning on `robot` itself with
/// the whole terrain in view.
fn controller<'a>(settings: &'a MpcSettings, robot: &'a Robot, max_cycles: usize) -> Player<'a> {
    Box::new(move |terrain, start| {
        let mut mpc = ModelPredictive::new(settings.clone(), robot.params().clone(), terrain.clone())?;
        let result = policy::play(&mut mpc, robot, terrain, start, &SimOptions::default(), max_cycles)?;
        Ok((result, mpc.work()))
    })
}

/// A policy file of the study: its row's name, its text and the training it records.
struct PolicyFile {
    name: String,
    text: String,
    training_episodes: u64,
}

/// The `--policy [NAME=]FILE` flags' files, read and checked: each loads, was recorded on the
/// study's robot, and names a row of its own.
fn policy_files(flags: &[String], robot: &hopper_core::RobotParams) -> CliResult<Vec<PolicyFile>> {
    const BUILT_IN: [&str; 5] = ["fixed", "open_loop_flat", "open_loop_retrained", "feedback", "model_predictive"];
    let mut files: Vec<PolicyFile> = vec![];
    for flag in flags {
        let (name, path) = match flag.split_once('=') {
            Some((name, path)) => (name.to_string(), PathBuf::from(path)),
            None => {
                let path = PathBuf::from(flag);
                let stem = path.file_stem().map_or_else(|| flag.clone(), |s| s.to_string_lossy().into_owned());
                (stem, path)
            }
        };
        let bad = |why: String| CliError::input(format!("--policy {flag}: {why}"));
        let text = io::read_text("--policy", &path)?;
        let loaded = policy::load(&text, None).map_err(|e| bad(e.to_string()))?;
        if &loaded.recorded.robot != robot {
            return Err(bad("its robot differs from the study's (give the same --robot/--preset)".into()));
        }
        if name.is_empty() || BUILT_IN.contains(&name.as_str()) || files.iter().any(|f| f.name == name) {
            return Err(bad(format!("row name {name:?} is taken or empty (give NAME=FILE)")));
        }
        files.push(PolicyFile { name, text, training_episodes: loaded.recorded.training_episodes.unwrap_or(0) });
    }
    Ok(files)
}

/// The player of the policy file `text` (each episode plays a fresh load of it).
fn file_player<'a>(text: &'a str, robot: &'a Robot, max_cycles: usize) -> Player<'a> {
    Box::new(move |terrain, start| {
        let mut p = policy::load(text, None)?.policy;
        let result = policy::play(p.as_mut(), robot, terrain, start, &SimOptions::default(), max_cycles)?;
        Ok((result, p.work()))
    })
}

/// Runs `hopper study generalization`.
pub fn run(a: Args) -> CliResult<()> {
    let t0 = Instant::now();
    let protocol = Protocol {
        train_seeds: seed_range("--train-seeds", &a.train_seeds)?,
        test_seeds: seed_range("--test-seeds", &a.test_seeds)?,
        max_height: a.max_height,
        max_steps: a.max_steps,
        start: Start::default(),
        runs: a.runs,
        episodes: a.episodes,
        feedback_episodes: a.fb_episodes,
        retrain_terrains: a.retrain_terrains,
        seed: a.seed,
        ..Protocol::default()
    };
    protocol.validate().map_err(as_flag)?;
    if let Some(n) = a.jobs {
        io::check_jobs(n)?;
    }
    let _lock = io::prepare_out(
        &a.out,
        &[hopper_host::FileKind::document(hopper_core::generalization::GENERALIZATION_SCHEMA)],
        a.force,
    )?;
    let robot_params = a.robot.load()?;
    let mut learner = match &a.config {
        Some(path) => hopper_core::error::parse_toml::<LearnerConfig>("learner", &io::read_text("--config", path)?)
            .map_err(|e| CliError::input(format!("--config {}: {e}", path.display())))?,
        None => LearnerConfig::default(),
    };
    learner.max_steps = protocol.max_steps;
    let files = policy_files(&a.policy, &robot_params)?;
    let gen = |e: CoreError| CliError::input(format!("--max-height: {e}"));
    let train = protocol.train_terrains().map_err(gen)?;
    let test = protocol.test_terrains().map_err(gen)?;
    let test_records: Vec<TestTerrain> =
        test.iter().zip(protocol.test_seeds[0]..).map(|(t, s)| TestTerrain::of(s, t)).collect();
    // More re-trained terrains than test terrains runs (and records) every test terrain.
    let n_retrain = protocol.retrain_terrains.min(test.len());
    let protocol = Protocol { retrain_terrains: n_retrain, ..protocol };

    // The campaigns: flat-trained open loop, feedback over the training terrains, and one
    // open-loop run on each re-trained test terrain.
    let open_loop = LearnerConfig { bins: vec![], ..learner.clone() };
    let campaign = |terrains: Vec<Terrain>, learner: LearnerConfig, policy, runs, episodes| {
        let mut terrains = terrains;
        let first = terrains.remove(0);
        let mut c = CampaignConfig::new(robot_params.clone(), first, learner, runs, episodes);
        c.extra_terrains = terrains;
        c.seed = protocol.seed;
        c.start = protocol.start;
        let c = c.with_policy(policy);
        c.validate().map_err(|e| match (&a.config, &e) {
            (Some(p), CoreError::Learn(_)) => CliError::input(format!("--config {}: {e}", p.display())),
            _ => CliError::from(e),
        })?;
        Ok::<_, CliError>(c)
    };
    let mut configs = vec![
        campaign(vec![Terrain::flat()], open_loop.clone(), PolicyKind::OpenLoop, protocol.runs, protocol.episodes)?,
        campaign(train.clone(), learner, PolicyKind::Feedback, protocol.runs, protocol.feedback_episodes)?,
    ];
    for t in &test[..n_retrain] {
        configs.push(campaign(vec![t.clone()], open_loop.clone(), PolicyKind::OpenLoop, 1, protocol.episodes)?);
    }
    let jobs: Vec<Job> = configs
        .iter()
        .enumerate()
        .flat_map(|(c, config)| (0..config.runs).map(move |run| Job { config: c, run }))
        .collect();
    let total: usize = configs.iter().map(|c| c.runs * c.episodes).sum();
    let progress = Progress::new("generalization: training", total as u64);
    let interrupted = interrupt_flag();
    let done: Mutex<Vec<(Job, RunResult)>> = Mutex::new(vec![]);
    let on_done = |job: Job, run: RunResult| done.lock().expect("no thread panics while holding it").push((job, run));
    let pool = io::thread_pool(a.jobs)?;
    let hz = configs[0].learner.actions_hz.clone();
    let robot = Robot::new(robot_params.clone())?;
    // The floor: every action-set frequency on every training terrain.
    let t_fixed = Instant::now();
    let fixed_steps: Vec<usize> = pool.install(|| {
        hz.par_iter()
            .flat_map_iter(|&w| train.iter().map(move |t| (w, t)))
            .map(|(w, t)| {
                let r = simulate(&robot, t, &protocol.start, &vec![w; protocol.max_steps], &SimOptions::default())?;
                Ok(r.outcome.cycles_completed)
            })
            .collect::<Result<_, CoreError>>()
    })?;
    let means: Vec<usize> = fixed_steps.chunks(train.len()).map(|c| c.iter().sum()).collect();
    let best = (0..hz.len()).fold(0, |b, i| if means[i] > means[b] { i } else { b });
    let fixed_secs = t_fixed.elapsed().as_secs_f64();
    let t_train = Instant::now();
    if run_jobs(&configs, &jobs, a.jobs, &progress, &interrupted, &on_done)? {
        return Err(CliError { code: 130, message: "interrupted: no study file written (rerun it)".into() });
    }
    let train_secs = t_train.elapsed().as_secs_f64();
    let mut done = done.into_inner().expect("no thread panicked");
    done.sort_by_key(|(j, _)| (j.config, j.run));
    let runs_of =
        |c: usize| -> Vec<RunResult> { done.iter().filter(|(j, _)| j.config == c).map(|(_, r)| r.clone()).collect() };
    let flat_doc = CampaignDoc::new(configs[0].clone(), runs_of(0));
    let fb_doc = CampaignDoc::new(configs[1].clone(), runs_of(1));
    let trained = Trained {
        fixed_hz: hz[best],
        fixed_cost: (hz.len() * train.len()) as u64,
        flat_best: flat_doc.summary.as_ref().expect("every run finished").best.policy.clone(),
        feedback: fb_doc.feedback_policy(None)?.1,
        retrained: (0..n_retrain)
            .map(|i| {
                let r = &runs_of(2 + i)[0];
                Score { steps: r.best.steps, distance: r.best.distance }
            })
            .collect(),
    };
    drop(configs);

    let settings = MpcSettings { actions_hz: hz.clone(), ..MpcSettings::default() };
    // Every evaluation episode, on one pool: (method, terrain or start).
    let mut plays: Vec<(&str, Player)> = vec![
        ("fixed", player(OpenLoop::new(vec![trained.fixed_hz; protocol.max_steps])?, &robot, usize::MAX)),
        ("open_loop_flat", player(OpenLoop::new(trained.flat_best.clone())?, &robot, usize::MAX)),
        ("feedback", player(Greedy::new(&trained.feedback), &robot, usize::MAX)),
    ];
    for f in &files {
        plays.push((&f.name, file_player(&f.text, &robot, protocol.max_steps)));
    }
    if !a.no_upper_bound {
        plays.push(("model_predictive", controller(&settings, &robot, protocol.max_steps)));
    }
    let flat = Terrain::flat();
    let starts: Vec<Start> = protocol.starts().iter().map(|&(y0, xdot0)| Start { y0, xdot0 }).collect();
    let flat = &flat;
    let tasks: Vec<(usize, &Terrain, Start)> = (0..plays.len())
        .flat_map(|m| {
            let on_test = test.iter().map(move |t| (m, t, protocol.start));
            on_test.chain(starts.iter().map(move |&s| (m, flat, s)))
        })
        .collect();
    let eval_progress = Progress::new("generalization: evaluation", tasks.len() as u64);
    let t_eval = Instant::now();
    // Err(None): interrupted.
    let scores: Result<Vec<(Score, u64, DecisionWork)>, Option<CoreError>> = pool.install(|| {
        tasks
            .par_iter()
            .with_max_len(1)
            .map(|&(m, terrain, start)| {
                if interrupted.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err(None);
                }
                let (result, work) = (plays[m].1)(terrain, &start)?;
                eval_progress.tick();
                Ok((Score::of(&result), result.cycles.len() as u64, work))
            })
            .collect()
    });
    eval_progress.finish();
    let scores = match scores {
        Ok(s) => s,
        Err(Some(e)) => return Err(e.into()),
        Err(None) => {
            return Err(CliError { code: 130, message: "interrupted: no study file written (rerun it)".into() })
        }
    };
    let eval_secs = t_eval.elapsed().as_secs_f64();
    let per = test.len() + starts.len();
    let mut methods = vec![];
    let method = |m: usize, name: String, cost: u64| {
        let s: Vec<Score> = scores[m * per..(m + 1) * per].iter().map(|r| r.0.clone()).collect();
        Method::new(plays[m].0, name, cost, s[..test.len()].to_vec(), Some(s[test.len()..].to_vec()), &test_records)
    };
    // The work of a method's decisions over all its episodes (zero but for the controller).
    let work = |m: usize| {
        let (mut decisions, mut total) = (0, DecisionWork::default());
        for (_, n, w) in &scores[m * per..(m + 1) * per] {
            decisions += n;
            total.cycles_simulated += w.cycles_simulated;
            total.rhs_evals += w.rhs_evals;
        }
        MethodWork::new(decisions, total)
    };
    let index = |key: &str| plays.iter().position(|p| p.0 == key);
    methods.push(method(0, format!("fixed {} Hz (floor)", trained.fixed_hz), trained.fixed_cost));
    methods.push(method(1, "1. open-loop, flat-trained".into(), (protocol.runs * protocol.episodes) as u64));
    methods.push(Method::new(
        "open_loop_retrained",
        "2. open-loop, re-trained per terrain".into(),
        (n_retrain * protocol.episodes) as u64,
        trained.retrained,
        None,
        &test_records,
    ));
    methods.push(method(2, "3. feedback (binned Q)".into(), (protocol.runs * protocol.feedback_episodes) as u64));
    for f in &files {
        let m = index(&f.name).expect("every file has its player");
        methods.push(method(m, f.name.clone(), f.training_episodes));
    }
    if let Some(m) = index("model_predictive") {
        let mut bound = method(m, "upper bound: model-predictive".into(), 0);
        bound.decision_work = Some(work(m));
        methods.push(bound);
    }
    let controller = (!a.no_upper_bound).then_some(settings.clone());
    let doc = GeneralizationDoc::new(
        protocol,
        robot_params,
        fb_doc.config.learner.clone(),
        controller,
        test_records,
        methods,
    );
    io::write_atomic(&a.out, report::to_json(&doc).as_bytes())?;
    println!(
        "wrote {}: {} methods on {} test terrains and {} starts in {:.1} s (floor {:.1} s, training {:.1} s, evaluation {:.1} s)",
        a.out.display(),
        doc.methods.len(),
        doc.test_terrains.len(),
        starts.len(),
        t0.elapsed().as_secs_f64(),
        fixed_secs,
        train_secs,
        eval_secs
    );
    for m in &doc.methods {
        let pooled = m.bin("0–3").map_or("no terrain up to 3 cm".to_string(), |s| {
            format!("median {} / mean {:.1} steps, {:.2} m", s.median_steps, s.mean_steps, s.mean_distance)
        });
        let starts = m.start_stats.as_ref().map_or(String::new(), |s| {
            format!("; perturbed starts median {} / mean {:.1} steps", s.median_steps, s.mean_steps)
        });
        println!("  {} ({} training episodes): up to 3 cm {pooled}{starts}", m.name, m.training_episodes);
    }
    Ok(())
}
