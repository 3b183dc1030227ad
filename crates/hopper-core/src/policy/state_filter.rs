//! The state the model-predictive controller plans from when what it observes is noisy: a
//! Kalman filter over the motor-cycle map (the `[filter]` table of a `--mpc` file).
//!
//! At each cycle start the filter predicts the state from its last estimate by simulating the
//! controller's model one cycle at the frequency played (the return map F, resumed as the
//! adapting controller's fit re-simulates a transition), carries the estimate's covariance
//! through F by divided differences ([`carried_covariance`]), adds the model's own error over a
//! cycle (`model`), and fuses the prediction with the observation, whose noise it is told
//! (`sensor`): the Kalman gain of the two covariances, the Joseph form for the new covariance.
//! An observation that the two spreads cannot explain (its normalised innovation squared above
//! `gate`), or a cycle the model predicts to fail, means the model missed something (a slip, a
//! riser): the filter starts again from the observation, with the sensor's covariance. So does
//! the first cycle, and any cycle after one it did not see decided.
//!
//! The filter costs 2·8 + 1 simulated cycles a decision (a third of a decision's own), counted
//! in the decision's work.

use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

use super::adaptive::{cycle_end, SensorNoise};
use super::DecisionWork;
use crate::dynamics::DIM;
use crate::error::{check, CoreError};
use crate::sim::Robot;
use crate::terrain::Terrain;

/// An 8 × 8 matrix over the state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`, in its units squared.
type Cov = SMatrix<f64, DIM, DIM>;
/// A state vector.
type Vector = SMatrix<f64, DIM, 1>;

/// The step of [`carried_covariance`]'s differences, in units of the direction moved: √3, the
/// divided-difference filter's choice for a Gaussian (Nørgaard, Poulsen and Ravn 2000, "New
/// developments in state estimation for nonlinear systems"), whose fourth moment it matches.
pub const SPREAD_STEP: f64 = 1.732_050_807_568_877_2;

/// `initial` plus the covariance of `start`'s spread carried through `map` (start state → end
/// state, `None` where the cycle fails; called on `start` first) by the second-order divided-difference filter of
/// Nørgaard, Poulsen and Ravn (their DD2), the spread given by a square root `sqrt` of its
/// covariance (`sqrt·sqrtᵀ`; column j one direction). With `h` = [`SPREAD_STEP`] and `f±ⱼ =
/// map(start ± h·sⱼ)`, the carried part is `Σⱼ (aⱼaⱼᵀ + bⱼbⱼᵀ)`, `aⱼ = (f+ⱼ − f−ⱼ)/(2h)` (the
/// Jacobian times the column: a linear map's `J·P·Jᵀ`, exactly) and `bⱼ = √(h² − 1)/(2h²)·(f+ⱼ +
/// f−ⱼ − 2·map(start))` (the curvature: exact for a quadratic map, whose variance a
/// linearisation underestimates). Where one side fails, `aⱼ` is one-sided and `bⱼ` left out;
/// where both do, the direction is carried as nothing.
pub fn carried_covariance(
    start: &[f64; DIM],
    sqrt: &Cov,
    initial: Cov,
    mut map: impl FnMut(&[f64; DIM]) -> Option<[f64; DIM]>,
) -> Cov {
    let centre = map(start).map(Vector::from);
    let h = SPREAD_STEP;
    let curvature = (h * h - 1.0).sqrt() / (2.0 * h * h);
    let mut cov = initial;
    for j in 0..DIM {
        let mut moved = |d: f64| {
            let mut x = *start;
            for (i, v) in x.iter_mut().enumerate() {
                *v += d * sqrt[(i, j)];
            }
            map(&x).map(Vector::from)
        };
        let (plus, minus) = (moved(h), moved(-h));
        let (a, b) = match (plus, minus, centre) {
            (Some(p), Some(m), Some(c)) => ((p - m) / (2.0 * h), Some((p + m - 2.0 * c) * curvature)),
            (Some(p), Some(m), None) => ((p - m) / (2.0 * h), None),
            (Some(p), None, Some(c)) => ((p - c) / h, None),
            (None, Some(m), Some(c)) => ((c - m) / h, None),
            _ => continue,
        };
        cov += a * a.transpose();
        if let Some(b) = b {
            cov += b * b.transpose();
        }
    }
    cov
}

/// The filter's settings (every key optional; `[filter]` alone filters with the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterSettings {
    /// The sensor's noise it assumes, one standard deviation per kind of quantity (default: the
    /// controller's `[noise]` table, the spread without the draws; with neither, the
    /// observation is taken as it is and nothing is simulated).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor: Option<SensorNoise>,
    /// The model's own error over one cycle it assumes, one standard deviation per kind of
    /// quantity, each ≥ 0 (default: a quarter of the sensor's, [`DEFAULT_MODEL_SHARE`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<SensorNoise>,
    /// The normalised innovation squared above which it starts again from the observation
    /// (default 26.12: the χ² distribution's 99.9 % point at 8 degrees of freedom).
    pub gate: f64,
}

/// [`FilterSettings::model`]'s default as a share of the sensor's spread: the best of 0.1, 0.25,
/// 0.5 and 1 for the controller on the nominal robot under the benchmark's observation noise, on
/// the validation terrains 2000–2019 up to 3 cm and the perturbed starts (docs/robustness.md).
pub const DEFAULT_MODEL_SHARE: f64 = 0.25;

/// [`FilterSettings::gate`]'s default: the 99.9 % point of χ² with 8 degrees of freedom.
pub const DEFAULT_GATE: f64 = 26.12;

impl Default for FilterSettings {
    fn default() -> Self {
        FilterSettings { sensor: None, model: None, gate: DEFAULT_GATE }
    }
}

impl FilterSettings {
    /// Checks the settings; errors name the field (`mpc.filter.model.angle_rad`).
    pub fn validate(&self) -> Result<(), CoreError> {
        if let Some(s) = &self.sensor {
            s.validate_as("mpc.filter.sensor")?;
        }
        if let Some(m) = &self.model {
            for (field, v) in m.by_field() {
                let field = format!("mpc.filter.model.{field}");
                check(&field, v, v.is_finite() && (0.0..=1.0).contains(&v), "must be in [0, 1]")?;
            }
        }
        let g = self.gate;
        check("mpc.filter.gate", g, g.is_finite() && g > 0.0, "must be finite and > 0")
    }
}

/// The filter's estimate at the last decision and what was played from it.
#[derive(Debug, Clone)]
struct Last {
    /// The cycle it was decided at.
    cycle: usize,
    estimate: [f64; DIM],
    cov: Cov,
    /// The frequency played before that decision, Hz (`None` at the start pose, or where it
    /// was not told).
    before_hz: Option<f64>,
    /// The frequency played from it, Hz (`None` until told).
    played_hz: Option<f64>,
}

/// The running filter of one controller.
#[derive(Debug, Clone)]
pub(crate) struct StateFilter {
    /// The sensor's covariance, diagonal.
    sensor: Cov,
    /// The model's error over a cycle, diagonal.
    model: Cov,
    gate: f64,
    last: Option<Last>,
}

impl StateFilter {
    /// The filter of `settings`, the sensor's spread `sigma` per state entry where the settings
    /// do not give one; `None` where neither gives a sensor (observations are exact).
    pub(crate) fn new(settings: &FilterSettings, sigma: Option<[f64; DIM]>) -> Option<Self> {
        let sensor = settings.sensor.as_ref().map(SensorNoise::sigma).or(sigma)?;
        let model = settings.model.as_ref().map_or(sensor.map(|s| DEFAULT_MODEL_SHARE * s), SensorNoise::sigma);
        let diag = |s: [f64; DIM]| Cov::from_diagonal(&s.map(|v| v * v).into());
        Some(StateFilter { sensor: diag(sensor), model: diag(model), gate: settings.gate, last: None })
    }

    /// The estimate at cycle `cycle` from the `observed` state, its model `robot` over `terrain`
    /// (the controller's view); the cycles it simulates are counted in `work`.
    pub(crate) fn estimate(
        &mut self,
        robot: &Robot,
        terrain: &Terrain,
        cycle: usize,
        observed: &[f64; DIM],
        work: &mut DecisionWork,
    ) -> [f64; DIM] {
        // Only the cycle right after the last estimate, with the frequencies that move it known.
        let last = self.last.take().filter(|l| cycle > 0 && cycle == l.cycle + 1);
        let before_hz = last.as_ref().and_then(|l| l.played_hz);
        let fused = last.and_then(|l| {
            let omega_hz = l.played_hz?;
            if l.cycle > 0 && l.before_hz.is_none() {
                return None;
            }
            let map = |x: &[f64; DIM]| cycle_end(robot, terrain, x, l.before_hz, omega_hz, work);
            let (predicted, cov) = predict(&l.estimate, &l.cov, self.model, map)?;
            fuse(&predicted, &cov, observed, &self.sensor, self.gate)
        });
        // Nothing to fuse, or a prediction the observation refutes: start again from it.
        let (estimate, cov) = fused.unwrap_or((*observed, self.sensor));
        self.last = Some(Last { cycle, estimate, cov, before_hz, played_hz: None });
        estimate
    }

    /// The frequency played from the last estimate, Hz (this controller's choice, or another's).
    pub(crate) fn played(&mut self, omega_hz: f64) {
        if let Some(l) = &mut self.last {
            l.played_hz = Some(omega_hz);
        }
    }

    /// Forgets the estimate: the next cycle starts again from its observation.
    pub(crate) fn reset(&mut self) {
        self.last = None;
    }
}

/// The prediction of one cycle of `map` from `estimate` of covariance `cov`, and its covariance
/// (the carried spread plus the model's error `model`); `None` where the model predicts the
/// cycle to fail or the covariance has no square root.
fn predict(
    estimate: &[f64; DIM],
    cov: &Cov,
    model: Cov,
    mut map: impl FnMut(&[f64; DIM]) -> Option<[f64; DIM]>,
) -> Option<([f64; DIM], Cov)> {
    let predicted = map(estimate)?;
    let sqrt = cov.cholesky()?.l();
    // carried_covariance maps the centre first: the prediction, not simulated twice.
    let mut centre = Some(predicted);
    let carried = carried_covariance(estimate, &sqrt, model, |x| centre.take().map_or_else(|| map(x), Some));
    Some((predicted, carried))
}

/// The Kalman update of `predicted` (covariance `cov`) by `observed` (the sensor's covariance
/// `sensor`): the estimate and its covariance, `None` where the normalised innovation squared
/// exceeds `gate` or the innovation's covariance has no factor.
fn fuse(
    predicted: &[f64; DIM],
    cov: &Cov,
    observed: &[f64; DIM],
    sensor: &Cov,
    gate: f64,
) -> Option<([f64; DIM], Cov)> {
    let innovation = Vector::from(*observed) - Vector::from(*predicted);
    let s = (cov + sensor).cholesky()?;
    if innovation.dot(&s.solve(&innovation)) > gate {
        return None;
    }
    // K = P Sᵀ⁻¹ … with S symmetric: K = (S⁻¹ P)ᵀ.
    let gain = s.solve(cov).transpose();
    let estimate = Vector::from(*predicted) + gain * innovation;
    let keep = Cov::identity() - gain;
    let cov = keep * cov * keep.transpose() + gain * sensor * gain.transpose();
    Some((estimate.into(), cov))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{RobotParams, DEFAULT_PRESET};
    use crate::policy::{ModelPredictive, MpcSettings, Noise};
    use crate::sim::{Episode, SimOptions, Start};

    /// The benchmark's observation noise (2 mm, 2 cm/s, 1°, 10°/s).
    fn noise(seed: u64) -> Noise {
        Noise {
            position_m: 0.002,
            velocity_mps: 0.02,
            angle_rad: 1f64.to_radians(),
            rate_radps: 10f64.to_radians(),
            seed,
        }
    }

    fn diag(v: [f64; DIM]) -> Cov {
        Cov::from_diagonal(&v.into())
    }

    #[test]
    fn a_full_spread_is_carried_through_a_linear_map_exactly() {
        // A correlated spread: P = L·Lᵀ with a full lower factor.
        let l = Cov::from_fn(|i, j| if j <= i { 0.1 + 0.05 * (i as f64) - 0.03 * (j as f64) } else { 0.0 });
        let a = Cov::from_fn(|i, j| ((i * 3 + j * 5) % 7) as f64 / 7.0 - 0.4);
        let c = Vector::from_fn(|i, _| i as f64);
        let linear = |x: &[f64; DIM]| Some((a * Vector::from(*x) + c).into());
        let initial = diag([0.5; DIM]);
        let got = carried_covariance(&[0.3; DIM], &l, initial, linear);
        let want = a * l * l.transpose() * a.transpose() + initial;
        assert!((got - want).abs().max() < 1e-12, "{got} against {want}");
        // A quadratic's variance is not a linearisation's: x ↦ x² of N(1, 0.1²) has variance
        // 4·0.1²·1 + 2·0.1⁴ per entry, which DD2 gets exactly.
        let got = carried_covariance(&[1.0; DIM], &diag([0.1; DIM]), Cov::zeros(), |x| Some(x.map(|v| v * v)));
        let want = 4.0 * 0.01 + 2.0 * 1e-4;
        assert!((0..DIM).all(|i| (got[(i, i)] - want).abs() < 1e-12), "{got}");
    }

    #[test]
    fn the_update_is_the_kalman_one() {
        // Diagonal covariances: per entry K = p/(p + r), the estimate pred + K·(z − pred), the
        // posterior variance p·r/(p + r).
        let (p, r) = ([1.0, 4.0, 0.25, 9.0, 1.0, 2.0, 3.0, 0.5], [1.0, 1.0, 1.0, 1.0, 4.0, 2.0, 1.0, 0.5]);
        let (pred, z) = ([0.0; DIM], [1.0, -1.0, 0.5, 2.0, 1.0, 0.0, -0.5, 1.0]);
        let (est, cov) = fuse(&pred, &diag(p), &z, &diag(r), 1e9).unwrap();
        for i in 0..DIM {
            let k = p[i] / (p[i] + r[i]);
            assert!((est[i] - k * z[i]).abs() < 1e-12, "entry {i}: {} against {}", est[i], k * z[i]);
            assert!((cov[(i, i)] - p[i] * r[i] / (p[i] + r[i])).abs() < 1e-12);
        }
        // A full prior: the posterior covariance is the information form's (P⁻¹ + R⁻¹)⁻¹.
        let l = Cov::from_fn(|i, j| if j <= i { 0.2 + 0.1 * ((i + j) % 3) as f64 } else { 0.0 });
        let prior = l * l.transpose();
        let (_, cov) = fuse(&pred, &prior, &z, &diag(r), 1e9).unwrap();
        let info = (prior.try_inverse().unwrap() + diag(r).try_inverse().unwrap()).try_inverse().unwrap();
        assert!((cov - info).abs().max() < 1e-9, "{cov} against {info}");
        // An innovation the spreads cannot explain is refused: z at 10 σ of an entry.
        let far = [10.0 * (p[0] + r[0]).sqrt(), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(fuse(&pred, &diag(p), &far, &diag(r), DEFAULT_GATE).is_none());
        assert!(fuse(&pred, &diag(p), &far, &diag(r), 101.0).is_some());
    }

    /// Plays the controller of `settings` on the nominal robot (its model) over flat ground for
    /// `cycles` cycles from a perturbed start: per cycle, the true state and the state it planned
    /// from.
    fn play(settings: MpcSettings, cycles: usize) -> Vec<([f64; DIM], [f64; DIM])> {
        let robot = Robot::new(RobotParams::preset(DEFAULT_PRESET).unwrap()).unwrap();
        let flat = Terrain::flat();
        let mut mpc = ModelPredictive::new(settings, robot.params().clone(), flat.clone()).unwrap();
        let start = Start { y0: 0.03, xdot0: 0.1 };
        let mut ep = Episode::new(&robot, &flat, start, SimOptions::default()).unwrap();
        let mut out = vec![];
        for k in 0..cycles {
            let w = mpc.decide_hz(k, ep.state()).unwrap();
            out.push((*ep.state(), *mpc.planned_from().unwrap()));
            ep.advance(w).unwrap();
            assert!(!ep.is_over(), "the controller falls at cycle {k}");
        }
        out
    }

    /// Root mean square of the planned-from state's error per entry, in units of the noise's σ.
    fn error_in_sigmas(run: &[([f64; DIM], [f64; DIM])], skip: usize) -> [f64; DIM] {
        let sigma = noise(0).sigma();
        let mut sq = [0.0; DIM];
        for (truth, planned) in &run[skip..] {
            for i in 0..DIM {
                sq[i] += ((planned[i] - truth[i]) / sigma[i]).powi(2);
            }
        }
        sq.map(|s| (s / (run.len() - skip) as f64).sqrt())
    }

    #[test]
    fn on_its_own_model_the_filter_plans_from_a_state_nearer_the_truth() {
        let noisy = MpcSettings { noise: Some(noise(7)), ..MpcSettings::default() };
        let filtered = MpcSettings { filter: Some(FilterSettings::default()), ..noisy.clone() };
        let raw = error_in_sigmas(&play(noisy, 24), 4);
        let est = error_in_sigmas(&play(filtered, 24), 4);
        // Unfiltered it plans from the observation: about one σ off in every entry.
        assert!(raw.iter().all(|&e| (0.5..1.6).contains(&e)), "{raw:?}");
        let mean = |e: &[f64; DIM]| e.iter().sum::<f64>() / DIM as f64;
        assert!(mean(&est) < 0.6 * mean(&raw), "filtered {est:?} against raw {raw:?}");
    }

    #[test]
    fn without_a_sensor_spread_the_filter_takes_the_observation_as_it_is() {
        let plain = play(MpcSettings::default(), 6);
        let told = MpcSettings { filter: Some(FilterSettings::default()), ..MpcSettings::default() };
        assert_eq!(play(told, 6), plain);
        assert!(plain.iter().all(|(truth, planned)| truth == planned));
        // Unfiltered settings are written as before: no `filter` key.
        let json = serde_json::to_string(&MpcSettings::default()).unwrap();
        assert!(!json.contains("filter"), "{json}");
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |text: &str| {
            let s: MpcSettings = match toml::from_str(text) {
                Ok(s) => s,
                Err(e) => return e.to_string(),
            };
            s.validate().unwrap_err().to_string()
        };
        let spread = "position_m = 0.002\nvelocity_mps = 0.02\nangle_rad = 0.01\nrate_radps = 0.1\n";
        assert!(bad("[filter]\ngate = 0.0\n").contains("mpc.filter.gate = 0"));
        let e = bad(&format!("[filter.model]\n{}", spread.replace("angle_rad = 0.01", "angle_rad = -1.0")));
        assert!(e.contains("mpc.filter.model.angle_rad = -1"), "{e}");
        let e = bad(&format!("[filter.sensor]\n{}", spread.replace("position_m = 0.002", "position_m = 0.0")));
        assert!(e.contains("mpc.filter.sensor.position_m = 0"), "{e}");
        assert!(bad("[filter]\nsigma = 1.0\n").contains("unknown field `sigma`"));
    }
}
