//! The JSON documents hopper writes, built in one place so that the CLI and the Python module
//! give the same bytes for the same request.

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::analysis::{best_fixed, FixedPoint, ReturnRow, SweepRow};
use crate::error::CoreError;
use crate::params::RobotParams;
use crate::scorecard::Scorecard;
use crate::sim::{SimResult, Start};
use crate::terrain::Terrain;

/// Schema tag of a simulation document (revision 1: the terrain's edges under `step`).
pub const SIM_SCHEMA: &str = "hopper.sim/2";

/// Schema tag of a return-map document (revision 1 was `hopper.return_map/1`, the same keys).
pub const RETURN_MAP_SCHEMA: &str = "hopper.return-map/2";

/// Schema tag of a fixed-frequency sweep document (revision 1: the terrain's edges under `step`).
pub const SWEEP_SCHEMA: &str = "hopper.sweep/2";

/// Schema tag of a fixed-point document (revision 1 was `hopper.fixed_points/1`, the same keys).
pub const FIXED_POINTS_SCHEMA: &str = "hopper.fixed-points/2";

/// Schema tag of a study document (`hopper study …`; revision 1: the terrains' edges under
/// `step`; 2: the leg cycles' statistics under `steps_max`, `steps_mean`; 3: the learner's
/// `max_steps` in `config`).
pub const STUDY_SCHEMA: &str = "hopper.study/4";

/// Schema tag of a scorecard document.
pub const SCORECARD_SCHEMA: &str = "hopper.scorecard/1";

/// Every schema tag hopper writes, by the name the Python module exports it under
/// (`hopper._hopper.SIM_SCHEMA`, …), so readers compare against these rather than copies.
pub const SCHEMAS: [(&str, &str); 10] = [
    ("SIM_SCHEMA", SIM_SCHEMA),
    ("CAMPAIGN_SCHEMA", crate::campaign::CAMPAIGN_SCHEMA),
    ("RETURN_MAP_SCHEMA", RETURN_MAP_SCHEMA),
    ("SWEEP_SCHEMA", SWEEP_SCHEMA),
    ("FIXED_POINTS_SCHEMA", FIXED_POINTS_SCHEMA),
    ("STUDY_SCHEMA", STUDY_SCHEMA),
    ("SCORECARD_SCHEMA", SCORECARD_SCHEMA),
    ("LINEAR_SCHEMA", crate::linear::LINEAR_SCHEMA),
    ("GENERALIZATION_SCHEMA", crate::generalization::GENERALIZATION_SCHEMA),
    ("ROBUSTNESS_SCHEMA", crate::robustness::ROBUSTNESS_SCHEMA),
];

/// The older schema tags hopper still reads, each with the current tag of its kind: a file of
/// the older tag is read (and replaced by a writer of that kind) as one of the current tag.
pub const OLDER_SCHEMAS: [(&str, &str); 17] = [
    ("hopper.return_map/1", RETURN_MAP_SCHEMA),
    ("hopper.fixed_points/1", FIXED_POINTS_SCHEMA),
    ("hopper.sim/1", SIM_SCHEMA),
    ("hopper.sweep/1", SWEEP_SCHEMA),
    ("hopper.study/1", STUDY_SCHEMA),
    ("hopper.study/2", STUDY_SCHEMA),
    ("hopper.study/3", STUDY_SCHEMA),
    (crate::campaign::CAMPAIGN_SCHEMA_V4, crate::campaign::CAMPAIGN_SCHEMA),
    (crate::campaign::CAMPAIGN_SCHEMA_V3, crate::campaign::CAMPAIGN_SCHEMA),
    (crate::campaign::CAMPAIGN_SCHEMA_V2, crate::campaign::CAMPAIGN_SCHEMA),
    (crate::campaign::CAMPAIGN_SCHEMA_V1, crate::campaign::CAMPAIGN_SCHEMA),
    ("hopper.linear/1", crate::linear::LINEAR_SCHEMA),
    ("hopper.linear/2", crate::linear::LINEAR_SCHEMA),
    ("hopper.mlp/1", crate::policy::MLP_SCHEMA),
    (crate::policy::MLP_SCHEMA_V2, crate::policy::MLP_SCHEMA),
    (crate::generalization::GENERALIZATION_SCHEMA_V4, crate::generalization::GENERALIZATION_SCHEMA),
    ("hopper.robustness/1", crate::robustness::ROBUSTNESS_SCHEMA),
];

/// The current tag of the kind `tag` is a revision of ([`OLDER_SCHEMAS`]), or `tag` itself.
pub fn current_schema(tag: &str) -> &str {
    OLDER_SCHEMAS.iter().find(|(old, _)| *old == tag).map_or(tag, |(_, current)| current)
}

/// The header line of a trajectory CSV ([`trajectory_csv`]).
pub const TRAJECTORY_CSV_HEADER: &str = "t,x,y,theta1,theta2,xdot,ydot,theta1dot,theta2dot,foot_x,foot_y,mode";

/// Legend of the trajectory's `mode` codes.
pub const MODE_LEGEND: [&str; 4] = ["flight", "slide_forward", "slide_backward", "stick"];

/// The `hopper.sim/2` document: everything needed to rerun the simulation, and its results.
pub fn sim_document(
    robot: &RobotParams,
    terrain: &Terrain,
    start: &Start,
    omegas_hz: &[f64],
    result: &SimResult,
) -> Value {
    json!({
        "schema": SIM_SCHEMA,
        "version": env!("CARGO_PKG_VERSION"),
        "robot": robot,
        "terrain": terrain,
        "start": start,
        "policy": omegas_hz,
        "events": result.events,
        "cycles": result.cycles,
        "outcome": result.outcome,
        "counters": result.counters,
        "trajectory": result.trajectory.as_ref().map(|t| {
            let mut v = serde_json::to_value(t).expect("a trajectory is plain numbers");
            v["mode_legend"] = json!(MODE_LEGEND);
            v
        }),
    })
}

/// The `hopper.return-map/2` document of the grid `y0s` (m) × `xdot0s` (m/s) × `omegas` (Hz).
///
/// `rows` are the grid's points in that nesting order, `y0` outermost and `omega` innermost, as
/// [`return_map_grid`] lists them; `robot` is the resolved parameters the rows were run with.
pub fn return_map_document(
    robot: &RobotParams,
    y0s: &[f64],
    xdot0s: &[f64],
    omegas: &[f64],
    rows: &[ReturnRow],
) -> Value {
    json!({
        "schema": RETURN_MAP_SCHEMA,
        "version": env!("CARGO_PKG_VERSION"),
        "robot": robot,
        "grid": {"y0": y0s, "xdot0": xdot0s, "omega": omegas},
        "rows": rows,
    })
}

/// The points `(y0, xdot0, omega)` of a return-map grid, `y0` outermost and `omega` innermost:
/// the order of a `hopper.return-map/2` document's rows. A grid whose document would not fit in
/// memory ([`crate::limits`]) is refused.
pub fn return_map_grid(y0s: &[f64], xdot0s: &[f64], omegas: &[f64]) -> Result<Vec<(f64, f64, f64)>, CoreError> {
    let points = y0s.len() as f64 * xdot0s.len() as f64 * omegas.len() as f64;
    crate::limits::check_memory("return map", points, "points", crate::limits::ROW_BYTES)?;
    let mut grid = Vec::with_capacity(y0s.len() * xdot0s.len() * omegas.len());
    for &y in y0s {
        for &x in xdot0s {
            grid.extend(omegas.iter().map(|&w| (y, x, w)));
        }
    }
    Ok(grid)
}

/// The `hopper.sweep/2` document: one row per frequency, each `cycles` motor cycles long from
/// `start`, and the best fixed frequency ([`best_fixed`]) if any hops forward throughout.
pub fn sweep_document(
    robot: &RobotParams,
    terrain: &Terrain,
    start: &Start,
    cycles: usize,
    rows: &[SweepRow],
) -> Value {
    let best = best_fixed(rows);
    json!({
        "schema": SWEEP_SCHEMA,
        "version": env!("CARGO_PKG_VERSION"),
        "robot": robot,
        "terrain": terrain,
        "start": start,
        "cycles": cycles,
        "rows": rows,
        "best": best.map(|b| json!({"omega": b.omega, "speed": b.speed, "distance": b.distance})),
    })
}

/// The Newton starts `[y0, xdot0]` (m, m/s) of a fixed-point search at `omegas` frequencies,
/// `y0` outermost: the order of a `hopper.fixed-points/2` document's `starts`. A search that
/// could find more fixed points than fit in memory ([`crate::limits`]) is refused.
pub fn fixed_point_starts(y0s: &[f64], xdot0s: &[f64], omegas: usize) -> Result<Vec<[f64; 2]>, CoreError> {
    let searches = y0s.len() as f64 * xdot0s.len() as f64 * omegas as f64;
    crate::limits::check_memory("fixed points", searches, "Newton searches", crate::limits::ROW_BYTES)?;
    Ok(y0s.iter().flat_map(|&y| xdot0s.iter().map(move |&x| [y, x])).collect())
}

/// The `hopper.fixed-points/2` document: the fixed points found from `starts`, frequency by
/// frequency in the order searched.
pub fn fixed_points_document(robot: &RobotParams, starts: &[[f64; 2]], rows: &[FixedPoint]) -> Value {
    json!({
        "schema": FIXED_POINTS_SCHEMA,
        "version": env!("CARGO_PKG_VERSION"),
        "robot": robot,
        "starts": starts,
        "rows": rows,
    })
}

/// The `hopper.scorecard/1` document: the robot, the random sequences per claim, the scorecard.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScorecardDoc {
    /// Always [`SCORECARD_SCHEMA`].
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// The resolved robot the claims were measured on.
    pub robot: RobotParams,
    /// Random sequences per random-sequence claim.
    pub random: usize,
    /// The claims and the step-climbing fractions.
    pub scorecard: Scorecard,
}

impl ScorecardDoc {
    /// The document of `card`, measured on `robot` with `random` sequences per claim.
    pub fn new(robot: &RobotParams, random: usize, card: Scorecard) -> Self {
        ScorecardDoc {
            schema: SCORECARD_SCHEMA.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            robot: robot.clone(),
            random,
            scorecard: card,
        }
    }

    /// The bytes hopper writes: [`to_sorted_json`].
    pub fn to_json(&self) -> String {
        to_sorted_json(self)
    }
}

/// Mean and max of the distance (m) and leg cycles over the runs of one study point, at one
/// episode per run (the last, or each run's best).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunStats {
    /// Largest distance, m.
    pub distance_max: f64,
    /// Mean distance, m.
    pub distance_mean: f64,
    /// Most leg cycles (`steps_max` before `hopper.study/3`, still read).
    #[serde(alias = "steps_max")]
    pub cycles_max: usize,
    /// Mean leg cycles (`steps_mean` before `hopper.study/3`, still read).
    #[serde(alias = "steps_mean")]
    pub cycles_mean: f64,
}

impl RunStats {
    /// The statistics of `(distance m, cycles)` pairs, one per run (at least one).
    pub fn of(values: &[(f64, usize)]) -> Self {
        let n = values.len() as f64;
        RunStats {
            distance_max: values.iter().map(|v| v.0).fold(f64::NEG_INFINITY, f64::max),
            distance_mean: values.iter().map(|v| v.0).sum::<f64>() / n,
            cycles_max: values.iter().map(|v| v.1).max().unwrap_or(0),
            cycles_mean: values.iter().map(|v| v.1 as f64).sum::<f64>() / n,
        }
    }
}

/// Per-episode mean and max over a study point's runs: the learning curves of Fig. 8.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Curves {
    /// Mean distance per episode, m.
    pub distance_mean: Vec<f64>,
    /// Largest distance per episode, m.
    pub distance_max: Vec<f64>,
    /// Mean leg cycles per episode (`steps_mean` before `hopper.study/3`, still read).
    #[serde(alias = "steps_mean")]
    pub cycles_mean: Vec<f64>,
    /// Most leg cycles per episode (`steps_max` before `hopper.study/3`, still read).
    #[serde(alias = "steps_max")]
    pub cycles_max: Vec<usize>,
}

/// One step height of the step-heights study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightRow {
    /// Step height, m (negative: down-steps).
    pub height: f64,
    /// The three-step course of that height.
    pub terrain: Terrain,
    /// The runs' last episode.
    #[serde(rename = "final")]
    pub last: RunStats,
    /// The runs' best episodes.
    pub best: RunStats,
    /// Learning curves over the runs.
    pub summary: Curves,
}

/// What every campaign of a study shares: the robot, the learner and the run counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyConfig {
    /// The robot.
    pub robot: RobotParams,
    /// The learner.
    pub learner: crate::learn::LearnerConfig,
    /// Learning runs per study point (written as `seeds`, the key study files have).
    #[serde(rename = "seeds")]
    pub runs: usize,
    /// Episodes per run.
    pub episodes: usize,
    /// Campaign seed of every study point.
    pub seed: u64,
    /// The start apex of every episode.
    pub start: Start,
}

/// The `hopper.study/4` document of the step-heights study (Fig. 7/8): one row per height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyDoc {
    /// Always [`STUDY_SCHEMA`].
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// Which study: `step-heights`.
    pub study: String,
    /// The campaigns' shared settings.
    pub config: StudyConfig,
    /// One row per step height, in the order asked.
    pub heights: Vec<HeightRow>,
}

impl StudyDoc {
    /// The step-heights document of campaigns `configs` (one per height in `heights`, m, all
    /// sharing the robot, learner and counts of the first) and each one's finished runs.
    pub fn step_heights(
        heights: &[f64],
        configs: &[crate::campaign::CampaignConfig],
        runs: &[Vec<crate::campaign::RunResult>],
    ) -> Result<Self, CoreError> {
        let c0 = configs.first().ok_or_else(|| CoreError::invalid("heights", 0, "needs at least one height"))?;
        let e = c0.episodes;
        let mut rows = Vec::with_capacity(configs.len());
        for ((&height, config), runs) in heights.iter().zip(configs).zip(runs) {
            let s = crate::campaign::summarize(runs, e)
                .ok_or_else(|| CoreError::invalid("runs", 0, &format!("height {height}: no finished run")))?;
            let at = |f: fn(&crate::campaign::RunResult) -> (f64, usize)| runs.iter().map(f).collect::<Vec<_>>();
            rows.push(HeightRow {
                height,
                terrain: config.terrain.clone(),
                last: RunStats::of(&at(|r| (r.distance[r.distance.len() - 1], r.cycles[r.cycles.len() - 1]))),
                best: RunStats::of(&at(|r| (r.best.distance, r.best.cycles))),
                summary: Curves {
                    distance_mean: s.distance_mean,
                    distance_max: s.distance_max,
                    cycles_mean: s.cycles_mean,
                    cycles_max: s.cycles_max,
                },
            });
        }
        Ok(StudyDoc {
            schema: STUDY_SCHEMA.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            study: "step-heights".into(),
            config: StudyConfig {
                robot: c0.robot.clone(),
                learner: c0.learner.clone(),
                runs: c0.runs,
                episodes: c0.episodes,
                seed: c0.seed,
                start: c0.start,
            },
            heights: rows,
        })
    }

    /// The bytes hopper writes: [`to_sorted_json`].
    pub fn to_json(&self) -> String {
        to_sorted_json(self)
    }
}

/// Serialises a document as [`to_json`] does but with every object's keys in sorted order, as
/// the documents built as `serde_json::Value` (sim, return map, sweep, fixed points, study,
/// scorecard) have always been written.
pub fn to_sorted_json<T: Serialize + ?Sized>(doc: &T) -> String {
    to_json(&serde_json::to_value(doc).expect("documents hold only finite numbers and strings"))
}

/// SHA-256 of `bytes`, in lowercase hex: every digest a document carries.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    use std::fmt::Write;
    Sha256::digest(bytes).iter().fold(String::with_capacity(64), |mut s, b| {
        write!(s, "{b:02x}").expect("writing to a String cannot fail");
        s
    })
}

/// Serialises a document compactly, with a final newline: the bytes hopper writes.
pub fn to_json<T: Serialize + ?Sized>(doc: &T) -> String {
    let mut s = serde_json::to_string(doc).expect("documents hold only finite numbers and strings");
    s.push('\n');
    s
}

/// The trajectory as CSV with a header row.
pub fn trajectory_csv(result: &SimResult) -> Option<String> {
    use std::fmt::Write;
    let t = result.trajectory.as_ref()?;
    let mut out = format!("{TRAJECTORY_CSV_HEADER}\n");
    for i in 0..t.t.len() {
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            t.t[i],
            t.x[i],
            t.y[i],
            t.theta1[i],
            t.theta2[i],
            t.xdot[i],
            t.ydot[i],
            t.theta1dot[i],
            t.theta2dot[i],
            t.foot_x[i],
            t.foot_y[i],
            MODE_LEGEND[t.mode[i] as usize]
        )
        .expect("writing to a String cannot fail");
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_nest_y0_outermost() {
        let g = return_map_grid(&[0.01, 0.02], &[0.0, 0.3], &[2.0, 2.5, 3.0]).unwrap();
        assert_eq!(g.len(), 12);
        assert_eq!(g[0], (0.01, 0.0, 2.0));
        assert_eq!(g[2], (0.01, 0.0, 3.0));
        assert_eq!(g[3], (0.01, 0.3, 2.0));
        assert_eq!(g[11], (0.02, 0.3, 3.0));
        let s = fixed_point_starts(&[0.02, 0.04], &[0.0, 0.3], 1).unwrap();
        assert_eq!(s, vec![[0.02, 0.0], [0.02, 0.3], [0.04, 0.0], [0.04, 0.3]]);
    }

    #[test]
    fn older_tags_read_as_the_current_tag_of_their_kind() {
        assert_eq!(current_schema("hopper.return_map/1"), RETURN_MAP_SCHEMA);
        assert_eq!(current_schema("hopper.fixed_points/1"), FIXED_POINTS_SCHEMA);
        assert_eq!(current_schema(SIM_SCHEMA), SIM_SCHEMA);
        assert_eq!(current_schema("hopper.nonsense/1"), "hopper.nonsense/1");
        for (old, current) in OLDER_SCHEMAS {
            let written = SCHEMAS.iter().any(|(_, tag)| *tag == current) || current == crate::policy::MLP_SCHEMA;
            assert!(written, "{old} maps to {current}, not written");
            let kind = |tag: &str| tag.split('/').next().unwrap().replace('_', "-");
            assert_eq!(kind(old), kind(current), "{old} is not a revision of {current}");
        }
    }

    #[test]
    fn documents_carry_their_schema_and_the_best_fixed_frequency() {
        let robot = RobotParams::default().resolved().unwrap();
        let row = |omega: f64, speed: f64| SweepRow {
            omega,
            status: crate::sim::Status::Completed,
            cycles_completed: 4,
            distance: speed * 2.0,
            speed,
            apex_mean: None,
            apex_std: None,
            gait1_fraction: 1.0,
            gait2_fraction: 0.0,
        };
        let rows = [row(2.0, 0.1), row(2.5, 0.3), row(3.0, -0.2)];
        let doc = sweep_document(&robot, &Terrain::flat(), &Start::default(), 4, &rows);
        assert_eq!(doc["schema"], SWEEP_SCHEMA);
        assert_eq!(doc["best"]["omega"], 2.5);
        assert_eq!(doc["rows"].as_array().unwrap().len(), 3);
        let doc = return_map_document(&robot, &[0.03], &[0.0], &[2.0], &[]);
        assert_eq!(doc["schema"], RETURN_MAP_SCHEMA);
        assert_eq!(doc["grid"]["omega"][0], 2.0);
        let doc = fixed_points_document(&robot, &[[0.03, 0.0]], &[]);
        assert_eq!(doc["schema"], FIXED_POINTS_SCHEMA);
        assert_eq!(doc["starts"][0][1], 0.0);
    }
}
