//! Body-dynamics analysis (the paper's §III, Fig. 3): the one-cycle return map from apex to
//! apex, fixed-frequency sweeps, and the fixed points of the return map with their stability.

use serde::{Deserialize, Serialize};

use crate::error::{check, CoreError};
use crate::sim::{named_or_failure, simulate, simulate_cancellable, Failure, Robot, SimOptions, Start, Status, Until};
use crate::terrain::Terrain;

/// How a return-map cycle ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReturnOutcome {
    /// It reached the next apex (`ok`).
    Ok,
    /// It completed without a flight to an apex within two cycles (`no_apex`).
    NoApex,
    /// A failure ended it (the failure's name).
    Failed(Failure),
}

impl ReturnOutcome {
    /// `ok`, `no_apex`, or the failure's name: what JSON and messages write.
    pub fn name(self) -> &'static str {
        match self {
            ReturnOutcome::Ok => "ok",
            ReturnOutcome::NoApex => "no_apex",
            ReturnOutcome::Failed(f) => f.name(),
        }
    }
}

impl std::fmt::Display for ReturnOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for ReturnOutcome {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for ReturnOutcome {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        named_or_failure(d, &[("ok", ReturnOutcome::Ok), ("no_apex", ReturnOutcome::NoApex)], ReturnOutcome::Failed)
    }
}

/// One point of the return map: a cycle at `omega` from an apex (`y0`, `xdot0`) to the next apex.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReturnRow {
    /// Start apex: foot clearance, m, and horizontal speed, m/s.
    pub y0: f64,
    /// See `y0`.
    pub xdot0: f64,
    /// Hip frequency, Hz.
    pub omega: f64,
    /// Next apex: foot clearance, m, and horizontal speed, m/s (`None` unless `ok`).
    pub y1: Option<f64>,
    /// See `y1`.
    pub xdot1: Option<f64>,
    /// Gait of the cycle's touchdown (1 or 2).
    pub gait: Option<u8>,
    /// `ok`, a failure reason (the paper's "more than one contact point" is `knee_touch` or
    /// `body_touch`, its "large threshold angles" `knee_flex_limit` / `knee_ext_limit`), or
    /// `no_apex` when no flight followed within two cycles.
    pub outcome: ReturnOutcome,
}

/// The next apex after one motor cycle at `omega_hz` from an apex at (`y0` m, `xdot0` m/s) on
/// flat ground (MODEL.md §5: θ2 at rest, θ̇2 = 0).
pub fn return_map_point(robot: &Robot, y0: f64, xdot0: f64, omega_hz: f64) -> Result<ReturnRow, CoreError> {
    let opts = SimOptions { until: Until::FirstApex, ..Default::default() };
    let res = simulate(robot, &Terrain::flat(), &Start { y0, xdot0 }, &[omega_hz], &opts)?;
    let gait = res.cycles.iter().find_map(|c| c.gait);
    let apex = res.cycles.iter().find_map(|c| c.apex_height_m);
    let mut row = ReturnRow { y0, xdot0, omega: omega_hz, y1: None, xdot1: None, gait, outcome: ReturnOutcome::NoApex };
    match (res.outcome.status, apex) {
        (Status::Failed(f), _) => row.outcome = ReturnOutcome::Failed(f),
        (Status::Completed, Some(h)) => {
            row.outcome = ReturnOutcome::Ok;
            row.y1 = Some(h);
            row.xdot1 = Some(res.final_state[4]);
        }
        (Status::Completed, None) => {}
    }
    Ok(row)
}

/// One frequency of a fixed-frequency sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Hip frequency, Hz.
    pub omega: f64,
    /// `completed` or the failure that ended the run.
    pub status: Status,
    /// Cycles completed.
    pub cycles_completed: usize,
    /// Distance, m (negative when it hopped backward).
    pub distance: f64,
    /// Mean speed, m/s.
    pub speed: f64,
    /// Mean and standard deviation of the cycles' first apex heights, m.
    pub apex_mean: Option<f64>,
    /// See `apex_mean`.
    pub apex_std: Option<f64>,
    /// Fractions of cycles with a touchdown in Gait 1 and Gait 2.
    pub gait1_fraction: f64,
    /// See `gait1_fraction`.
    pub gait2_fraction: f64,
}

/// Runs `cycles` cycles at the fixed frequency `omega_hz` and summarises them.
pub fn sweep_point(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    omega_hz: f64,
    cycles: usize,
) -> Result<SweepRow, CoreError> {
    let row = sweep_point_cancellable(robot, terrain, start, omega_hz, cycles, &|| false)?;
    Ok(row.expect("a run that is never cancelled runs to its end"))
}

/// [`sweep_point`], stopping with `Ok(None)` when `cancelled` says true (asked at least once
/// per motor cycle).
pub fn sweep_point_cancellable(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    omega_hz: f64,
    cycles: usize,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<SweepRow>, CoreError> {
    if cycles == 0 {
        return Err(CoreError::invalid("cycles", 0, "must be at least 1"));
    }
    let policy = vec![omega_hz; cycles];
    let Some(res) = simulate_cancellable(robot, terrain, start, &policy, &SimOptions::default(), cancelled)? else {
        return Ok(None);
    };
    let apexes: Vec<f64> = res.cycles.iter().filter_map(|c| c.apex_height_m).collect();
    let (mean, std) = if apexes.is_empty() {
        (None, None)
    } else {
        let m = apexes.iter().sum::<f64>() / apexes.len() as f64;
        let v = apexes.iter().map(|a| (a - m).powi(2)).sum::<f64>() / apexes.len() as f64;
        (Some(m), Some(v.sqrt()))
    };
    let n = res.cycles.len() as f64;
    let gait = |g: u8| res.cycles.iter().filter(|c| c.gait == Some(g)).count() as f64 / n;
    Ok(Some(SweepRow {
        omega: omega_hz,
        status: res.outcome.status,
        cycles_completed: res.outcome.cycles_completed,
        distance: res.outcome.distance,
        speed: res.outcome.speed,
        apex_mean: mean,
        apex_std: std,
        gait1_fraction: gait(1),
        gait2_fraction: gait(2),
    }))
}

/// The best fixed frequency: the fastest row that completed every cycle moving forward.
pub fn best_fixed(rows: &[SweepRow]) -> Option<&SweepRow> {
    rows.iter().filter(|r| r.status == Status::Completed && r.distance > 0.0).fold(
        None,
        |best: Option<&SweepRow>, r| match best {
            Some(b) if b.speed >= r.speed => Some(b),
            _ => Some(r),
        },
    )
}

/// A periodic apex state of the one-cycle map at one frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FixedPoint {
    /// Hip frequency, Hz.
    pub omega: f64,
    /// Apex foot clearance y*, m, and horizontal speed ẋ*, m/s.
    pub y: f64,
    /// See `y`.
    pub xdot: f64,
    /// Gait of the periodic cycle.
    pub gait: Option<u8>,
    /// Jacobian of the map (y, ẋ) → (y1, ẋ1) at the fixed point, row-major.
    pub jacobian: [[f64; 2]; 2],
    /// Its eigenvalues as (real, imaginary) pairs.
    pub eigenvalues: [[f64; 2]; 2],
    /// Whether both eigenvalues lie inside the unit circle.
    pub stable: bool,
    /// |map(y*, ẋ*) − (y*, ẋ*)| at the solution.
    pub residual: f64,
}

/// The next apex state (y1, ẋ1) and the cycle's gait.
type Image = ([f64; 2], Option<u8>);

/// The map (y0, ẋ0) → (y1, ẋ1) and the cycle's gait; `None` where the cycle fails.
fn apex_map(robot: &Robot, omega: f64, y: f64, xd: f64) -> Result<Option<Image>, CoreError> {
    if !(y > 0.0 && y <= 1.0 && xd.abs() <= 10.0) {
        return Ok(None);
    }
    let r = return_map_point(robot, y, xd, omega)?;
    Ok(match (r.y1, r.xdot1) {
        (Some(a), Some(b)) => Some(([a, b], r.gait)),
        _ => None,
    })
}

/// Eigenvalues of a 2×2 matrix as (re, im) pairs.
fn eigen2(j: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let tr = j[0][0] + j[1][1];
    let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    let disc = tr * tr / 4.0 - det;
    if disc >= 0.0 {
        let s = disc.sqrt();
        [[tr / 2.0 + s, 0.0], [tr / 2.0 - s, 0.0]]
    } else {
        let s = (-disc).sqrt();
        [[tr / 2.0, s], [tr / 2.0, -s]]
    }
}

/// Newton's method on `map(p) − p` from `guess`, with a finite-difference Jacobian. Returns
/// the fixed point if it converges to a residual below 1e-8.
pub fn refine_fixed_point(robot: &Robot, omega: f64, guess: [f64; 2]) -> Result<Option<FixedPoint>, CoreError> {
    check("omega", omega, omega > 0.0 && omega <= 100.0, "must be in (0, 100] Hz")?;
    let h = [1e-6, 1e-6];
    let mut p = guess;
    for _ in 0..30 {
        let Some((f, gait)) = apex_map(robot, omega, p[0], p[1])? else {
            return Ok(None);
        };
        let r = [f[0] - p[0], f[1] - p[1]];
        let mut jac = [[0.0; 2]; 2];
        for k in 0..2 {
            let mut q = p;
            q[k] += h[k];
            let Some((fk, _)) = apex_map(robot, omega, q[0], q[1])? else {
                return Ok(None);
            };
            for i in 0..2 {
                jac[i][k] = (fk[i] - f[i]) / h[k];
            }
        }
        let res = r[0].hypot(r[1]);
        if res < 1e-8 {
            let eig = eigen2(&jac);
            let stable = eig.iter().all(|e| e[0].hypot(e[1]) < 1.0);
            return Ok(Some(FixedPoint {
                omega,
                y: p[0],
                xdot: p[1],
                gait,
                jacobian: jac,
                eigenvalues: eig,
                stable,
                residual: res,
            }));
        }
        // Solve (J − I) Δ = −r.
        let a = [[jac[0][0] - 1.0, jac[0][1]], [jac[1][0], jac[1][1] - 1.0]];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        if det.abs() < 1e-12 {
            return Ok(None);
        }
        let d = [(-r[0] * a[1][1] + r[1] * a[0][1]) / det, (-r[1] * a[0][0] + r[0] * a[1][0]) / det];
        // Damp long jumps: the map is only piecewise smooth (gaits, contact sequences).
        let scale = (0.01 / d[0].abs().max(1e-300)).min(0.2 / d[1].abs().max(1e-300)).min(1.0);
        p = [p[0] + scale * d[0], p[1] + scale * d[1]];
    }
    Ok(None)
}

/// All fixed points at `omega` found by Newton from every grid start `(y, ẋ)`, merged where
/// they coincide (within 1e-6).
pub fn fixed_points(robot: &Robot, omega: f64, starts: &[[f64; 2]]) -> Result<Vec<FixedPoint>, CoreError> {
    let mut found: Vec<FixedPoint> = vec![];
    for &s in starts {
        if let Some(fp) = refine_fixed_point(robot, omega, s)? {
            if !found.iter().any(|f| (f.y - fp.y).abs() < 1e-6 && (f.xdot - fp.xdot).abs() < 1e-6) {
                found.push(fp);
            }
        }
    }
    found.sort_by(|a, b| a.y.total_cmp(&b.y));
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;

    fn robot() -> Robot {
        Robot::new(RobotParams::default()).unwrap()
    }

    /// A return-map outcome is written `ok`, `no_apex` or the failure's name and read back;
    /// a status name that is not an outcome (`completed`) is refused.
    #[test]
    fn return_outcomes_are_written_by_name_and_read_back() {
        for (o, name) in [
            (ReturnOutcome::Ok, "ok"),
            (ReturnOutcome::NoApex, "no_apex"),
            (ReturnOutcome::Failed(Failure::KneeTouch), "knee_touch"),
        ] {
            let json = serde_json::to_string(&o).unwrap();
            assert_eq!((json.as_str(), o.to_string().as_str()), (format!("\"{name}\"").as_str(), name));
            assert_eq!(serde_json::from_str::<ReturnOutcome>(&json).unwrap(), o);
        }
        let err = serde_json::from_str::<ReturnOutcome>("\"completed\"").unwrap_err().to_string();
        assert!(err.contains("`completed`") && err.contains("`no_apex`"), "{err}");
    }

    #[test]
    fn a_return_map_row_equals_a_direct_simulation() {
        let r = robot();
        let row = return_map_point(&r, 0.04, 0.2, 2.3).unwrap();
        let opts = SimOptions { until: Until::FirstApex, record_events: true, ..Default::default() };
        let res = simulate(&r, &Terrain::flat(), &Start { y0: 0.04, xdot0: 0.2 }, &[2.3], &opts).unwrap();
        let apex = res.events.iter().rev().find(|e| e.kind == crate::sim::EventKind::Apex).unwrap();
        let (_, foot) = r.model().knee_and_foot(&apex.state);
        assert_eq!(row.outcome, ReturnOutcome::Ok);
        assert_eq!(row.y1, Some(foot[1]));
        assert_eq!(row.xdot1, Some(apex.state[4]));
        assert!(row.gait.is_some());
    }

    #[test]
    fn a_fixed_point_is_found_again_from_a_perturbed_start() {
        let r = robot();
        // Search a coarse grid for one fixed point, then start Newton well off it.
        let starts: Vec<[f64; 2]> = [0.02, 0.04, 0.06].iter().flat_map(|&y| [0.0, 0.3].map(move |x| [y, x])).collect();
        let mut hit = None;
        for omega in [2.0, 2.5, 3.0, 3.3] {
            if let Some(fp) = fixed_points(&r, omega, &starts).unwrap().into_iter().next() {
                hit = Some(fp);
                break;
            }
        }
        let fp = hit.expect("some fixed point in 2–3.3 Hz");
        let (y1, _) = apex_map(&r, fp.omega, fp.y, fp.xdot).unwrap().unwrap();
        assert!((y1[0] - fp.y).abs() < 1e-8 && (y1[1] - fp.xdot).abs() < 1e-8);
        let again = refine_fixed_point(&r, fp.omega, [fp.y + 0.002, fp.xdot - 0.02]).unwrap().expect("converges");
        assert!((again.y - fp.y).abs() < 1e-6 && (again.xdot - fp.xdot).abs() < 1e-6, "{again:?} vs {fp:?}");
        // Eigenvalues solve the characteristic polynomial.
        let j = fp.jacobian;
        for e in fp.eigenvalues {
            let (re, im) = (e[0], e[1]);
            let tr = j[0][0] + j[1][1];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            let p_re = re * re - im * im - tr * re + det;
            let p_im = 2.0 * re * im - tr * im;
            assert!(p_re.abs() < 1e-9 && p_im.abs() < 1e-9);
        }
    }

    #[test]
    fn sweep_rows_summarise_the_run() {
        let r = robot();
        let row = sweep_point(&r, &Terrain::flat(), &Start::default(), 2.5, 10).unwrap();
        assert_eq!(row.status, Status::Completed);
        assert_eq!(row.cycles_completed, 10);
        assert!((row.speed - row.distance / 4.0).abs() < 1e-12);
        assert!((row.gait1_fraction + row.gait2_fraction) <= 1.0 + 1e-12);
        let back = SweepRow { distance: -1.0, speed: -0.2, ..row.clone() };
        let slow = SweepRow { speed: 0.1, omega: 1.5, ..row.clone() };
        let rows = vec![back, slow, row.clone()];
        let fastest = if row.speed >= 0.1 { row.omega } else { 1.5 };
        assert_eq!(best_fixed(&rows).unwrap().omega, fastest);
        assert!(sweep_point(&r, &Terrain::flat(), &Start::default(), 2.5, 0).is_err());
    }
}
