//! `hopper study robustness`: policies on robots that differ from their model
//! (docs/robustness.md). The plan, the episodes and the document are
//! `hopper_core::robustness`'s; this maps the episodes over the pool.

use std::path::{Path, PathBuf};
use std::time::Instant;

use hopper_core::generalization::Protocol;
use hopper_core::policy::{AdaptSettings, MpcSettings};
use hopper_core::robustness::{Contender, Plan, RobustnessDoc, Study, Variants, FLOOR_HZ, ROBUSTNESS_SCHEMA};
use hopper_core::Start;
use hopper_host::Progress;

use crate::error::{CliError, CliResult};
use crate::generalization::{as_flag, seed_range};
use crate::io;
use crate::runner::par_map;

/// Flags of `hopper study robustness`.
#[derive(clap::Args)]
pub struct Args {
    /// The nominal robot: the variants' base and the controller's model.
    #[command(flatten)]
    robot: io::RobotFlags,
    /// Robot variants (TOML, `[[variant]]` tables; default: the embedded set of docs/robustness.md).
    #[arg(long, value_name = "variants.toml")]
    variants: Option<PathBuf>,
    /// A policy file to judge (any kind `hopper simulate --policy` reads); repeatable.
    #[arg(long, value_name = "FILE")]
    policy: Vec<PathBuf>,
    /// A policy file to judge under the shield of the controller (--mpc's settings, planning on
    /// the nominal robot): its frequency unless the controller's lookahead finds no way on after
    /// it; repeatable, after the --policy rows.
    #[arg(long, value_name = "FILE")]
    shielded: Vec<PathBuf>,
    /// A policy file to judge under the shield of the adapting controller (--mpc's settings,
    /// --adapt's adaptation settings or the defaults): it judges on the model it fits to the
    /// cycles it observes, starting from the nominal robot; repeatable, after the --shielded rows.
    #[arg(long, value_name = "FILE")]
    adapt_shielded: Vec<PathBuf>,
    /// The model-predictive controller's settings (TOML, as MpcSettings; default: depth 3, expand 4).
    #[arg(long, value_name = "mpc.toml")]
    mpc: Option<PathBuf>,
    /// Leave out the model-predictive controller (the slowest policy: ~40 lookahead cycles a cycle).
    #[arg(long)]
    no_mpc: bool,
    /// Add the adapting controller (--mpc's settings, its model re-fitted to the cycles it
    /// observes, planning over an ensemble of robots until the fit is confident); settings from
    /// adapt.toml (parameters, window, min_cycles, iterations, prior_weight, restarts,
    /// restart_above, [ensemble], [observation_noise]), the defaults without one.
    #[arg(long, value_name = "adapt.toml", num_args = 0..=1, default_missing_value = "")]
    adapt: Option<String>,
    /// Test terrains: the benchmark's generator seeds A:B, both included.
    #[arg(long, value_name = "A:B", default_value = "1000:1099")]
    test_seeds: String,
    /// Largest obstacle, m, as for `study generalization`.
    #[arg(long, value_name = "M", default_value_t = 0.05, allow_negative_numbers = true)]
    max_height: f64,
    /// Motor cycles per episode; `--max-steps` is its old name.
    #[arg(long, alias = "max-steps", value_name = "N", default_value_t = 50)]
    max_cycles: usize,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output file (hopper.robustness/2).
    #[arg(long, default_value = "robustness.json")]
    out: PathBuf,
    /// Replace an --out file of another kind than this command writes (another document, a
    /// file hopper did not write).
    #[arg(long)]
    force: bool,
}

/// Runs `hopper study robustness`.
pub fn run(a: Args) -> CliResult<()> {
    let t0 = Instant::now();
    if let Some(n) = a.jobs {
        io::check_jobs(n)?;
    }
    let _lock = io::prepare_out(&a.out, &[hopper_host::FileKind::document(ROBUSTNESS_SCHEMA)], a.force)?;
    let protocol = Protocol {
        test_seeds: seed_range("--test-seeds", &a.test_seeds)?,
        max_height: a.max_height,
        max_cycles: a.max_cycles,
        start: Start::default(),
        ..Protocol::default()
    };
    protocol.validate().map_err(as_flag)?;
    let variants = match &a.variants {
        Some(path) => Variants::from_toml_str(&io::read_text("--variants", path)?)
            .map_err(|e| CliError::input(format!("--variants {}: {e}", path.display())))?,
        None => Variants::default_set(),
    };
    let contenders = contenders(&a)?;
    let study = Study { nominal: a.robot.load()?, variants, contenders, protocol };
    let plan = Plan::new(study).map_err(|e| CliError::input(e.to_string()))?;
    let progress = Progress::with_unit("robustness", plan.tasks().len() as u64, "episodes");
    let results = par_map(a.jobs, plan.tasks(), &progress, |t| plan.run_task(t))?;
    let doc = plan.assemble(&results);
    io::write_atomic(&a.out, doc.to_json().as_bytes())?;
    println!(
        "wrote {}: {} policies on {} variants, {} test terrains and {} starts in {:.1} s",
        a.out.display(),
        doc.variants[0].rows.len(),
        doc.variants.len(),
        doc.test_terrains.len(),
        doc.protocol.starts().len(),
        t0.elapsed().as_secs_f64()
    );
    print_rows(&doc);
    Ok(())
}

/// The policies the flags ask for, in table order: the policy files, the fixed floor, the
/// controller unless `--no-mpc`, the adapting controller with `--adapt`.
fn contenders(a: &Args) -> CliResult<Vec<Contender>> {
    let mut contenders = vec![];
    let label =
        |path: &Path| path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned());
    for path in &a.policy {
        contenders.push(Contender::File { name: label(path), text: io::read_text("--policy", path)? });
    }
    let settings = match &a.mpc {
        Some(path) => mpc_settings(path)?,
        None => MpcSettings::default(),
    };
    // One reading of --adapt's settings serves the adapting shields and the adapting row.
    let adaptation = match &a.adapt {
        Some(file) => io::adapt_settings(file)?,
        None => AdaptSettings::default(),
    };
    let shielded = a.shielded.iter().map(|p| ("--shielded", p, None));
    let adapting = a.adapt_shielded.iter().map(|p| ("--adapt-shielded", p, Some(adaptation.clone())));
    for (flag, path, adapt) in shielded.chain(adapting) {
        let text = io::read_text(flag, path)?;
        contenders.push(Contender::Shielded { name: label(path), text, settings: settings.clone(), adapt });
    }
    contenders.push(Contender::Fixed(FLOOR_HZ));
    if !a.no_mpc {
        contenders.push(Contender::ModelPredictive(settings.clone()));
    }
    if a.adapt.is_some() {
        contenders.push(Contender::Adaptive(settings, adaptation));
    }
    Ok(contenders)
}

/// The controller's settings of `--mpc FILE`, checked; errors name the file and the field.
fn mpc_settings(path: &Path) -> CliResult<MpcSettings> {
    let bad = |e: hopper_core::CoreError| CliError::input(format!("--mpc {}: {e}", path.display()));
    let s: MpcSettings = hopper_core::error::parse_toml("mpc", &io::read_text("--mpc", path)?).map_err(bad)?;
    s.validate().map_err(bad)?;
    Ok(s)
}

/// One line per variant, then one per policy on it: steps and distance (median / mean / min),
/// the controller's prediction error and an adapting controller's fit.
fn print_rows(doc: &RobustnessDoc) {
    for v in &doc.variants {
        println!("{}", v.variant.name);
        for r in &v.rows {
            let Some(s) = &r.all else { continue };
            let err = r.prediction_error_m.as_ref().map_or(String::new(), |e| {
                format!("; prediction error median {:.1} / p90 {:.1} mm", 1e3 * e.median_m, 1e3 * e.p90_m)
            });
            let fit = r.adaptation.as_ref().map_or(String::new(), |f| {
                let est: Vec<String> =
                    f.parameters.iter().zip(&f.final_estimate_median).map(|(p, v)| format!("{p} {v:.3}")).collect();
                let sv: Vec<String> = f.singular_values_median.iter().map(|v| format!("{v:.3}")).collect();
                format!("; fitted (median) {}; singular values {}", est.join(", "), sv.join(", "))
            });
            println!(
                "  {:<48} steps {} / {:.1} / {}, distance {:.2} / {:.2} / {:.2} m{err}{fit}",
                r.policy,
                s.median_cycles,
                s.mean_cycles,
                s.min_cycles,
                s.median_distance_m,
                s.mean_distance_m,
                s.min_distance_m
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The files docs/robustness.md's commands name, as the study reads them: a `[[variant]]`
    /// file through `--variants` (every variant applied to the default robot), an `adapt*.toml`
    /// through `--adapt`, a plant of `plant-model/` through `--robot`, the rest through `--mpc`.
    /// A key renamed in the core without its example breaks here, not in a user's hands.
    #[test]
    fn every_example_file_of_the_robustness_study_is_read_as_its_flag_reads_it() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
        let nominal = hopper_core::params::RobotParams::preset(hopper_core::params::DEFAULT_PRESET).unwrap();
        let mut read = vec![];
        for dir in ["robustness", "benchmark/plant-model"] {
            let mut files: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect();
            files.sort();
            for path in files {
                let text = std::fs::read_to_string(&path).unwrap();
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                let kind = if text.contains("[[variant]]") {
                    let v = Variants::from_toml_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
                    v.robots(&nominal).unwrap_or_else(|e| panic!("{name}: {e}"));
                    "variants"
                } else if name.starts_with("adapt") {
                    io::adapt_settings(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{name}: {}", e.message));
                    "adapt"
                } else if dir.ends_with("plant-model") {
                    let plant = io::load_robot(Some(&path), None).unwrap_or_else(|e| panic!("{name}: {}", e.message));
                    assert_ne!(plant, nominal, "{name} changes nothing");
                    "robot"
                } else {
                    mpc_settings(&path).unwrap_or_else(|e| panic!("{name}: {}", e.message));
                    "mpc"
                };
                read.push((name, kind));
            }
        }
        // The deeper searches the docs measure are what their files ask for.
        for depth in [4, 5] {
            let deep = mpc_settings(&root.join(format!("robustness/depth{depth}.toml"))).unwrap();
            assert_eq!((deep.depth, deep.expand), (depth, MpcSettings::default().expand));
        }
        for kind in ["variants", "adapt", "robot", "mpc"] {
            assert!(read.iter().any(|(_, k)| *k == kind), "no {kind} file among {read:?}");
        }
    }
}
