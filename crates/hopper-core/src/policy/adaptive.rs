//! The adapting model-predictive controller: a [`ModelPredictive`] whose model is re-fitted to
//! the cycles it has seen.
//!
//! At every cycle start the controller keeps the last `window` transitions it observed: the
//! state at a cycle's start, the frequency it played, the state at the next cycle's start. It
//! re-fits a few parameters of its model (the ground's friction, the hip servo's gains and
//! delay, a mass scale, and on request the knee spring; [`AdaptParam`]) by Levenberg–Marquardt
//! least squares: each transition is re-simulated on the candidate model from its observed
//! start with its played frequency ([`Episode::resume`]; the first cycle from the start pose,
//! [`Episode::new`]), and the
//! residual is the gap between that end state and the observed one, each entry divided by a
//! typical scale ([`RESIDUAL_SCALE`]). The Jacobian is by forward differences; a weak prior
//! pulls every parameter toward the nominal robot, so a parameter the cycles do not inform stays
//! where it was. A fit far off at the current estimate first restarts from the cheapest of a
//! few points (the nominal robot, each parameter moved alone; [`AdaptSettings::restarts`]), and
//! iterates until converged ([`CONVERGED`]). The search then plans on the fitted model.
//!
//! While the fit is young the controller plans robustly instead ([`EnsembleSettings`]): each
//! first action is scored on every member of an ensemble of plausible robots (the current
//! estimate and robots drawn from a robot distribution, [`crate::distribution`]) by how many
//! actions survive one more cycle after it, and the action whose worst member is best is played
//! (then the sum over members, then their progress). Once the fit is confident (its window holds
//! `confident_cycles` transitions and its mean squared residual per entry is at most
//! `confident_residual`) it plans on the fitted model for the rest of the episode, or once the
//! ensemble has decided `max_cycles` cycles, whatever the criterion says.
//!
//! Told its sensor's noise ([`AdaptSettings::observation_noise`]), the controller weighs each
//! transition's residual by what that noise explains: the noise of the observed start carried
//! through the cycle and the observed end's own ([`propagated_covariance`]) give the residual's
//! covariance, the fit is generalised least squares on the whitened residuals, and the fit is
//! confident once their mean square per entry is at most `confident_noise`.
//!
//! Which parameters the cycles inform is what the Jacobian's singular values say: every fit
//! records them ([`Fit`]), in units of residual per typical change of a parameter
//! ([`AdaptParam::typical`]). A zero residual leaves the estimate where it is, so on the robot it
//! models the controller is the fixed-model one, to the bit.

use std::sync::Arc;

use nalgebra::{DVector, SMatrix};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::distribution::{Parameter, RobotDistribution, Spread};
use crate::dynamics::DIM;
use crate::error::{check, CoreError};
use crate::least_squares::{LeastSquares, Prior};
use crate::params::RobotParams;
use crate::sim::{Episode, Robot, SimOptions, Start};
use crate::terrain::Terrain;

use super::state_filter::carried_covariance;
use super::{model_predictive, DecisionWork, ModelPredictive, MpcSettings, Noise, Policy, View};

/// A parameter the controller adapts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdaptParam {
    /// A factor on both friction coefficients, μ_stick and μ_slide (dimensionless, 1 nominal).
    FrictionScale,
    /// A factor on both hip gains, Kp and Kd (dimensionless, 1 nominal).
    HipGainScale,
    /// The hip servo's pure delay `hip.delay_s`, s (the nominal robot's own value to start).
    HipDelayS,
    /// A factor on every mass and segment inertia (mb, m1, m2, I1, I2; dimensionless).
    MassScale,
    /// A factor on the knee spring's constant Ksp (dimensionless, 1 nominal). Not fitted by
    /// default: the cycles inform it two orders of magnitude less than the other four
    /// (docs/robustness.md).
    KneeSpringScale,
}

impl AdaptParam {
    /// Every parameter.
    pub const ALL: [AdaptParam; 5] = [
        AdaptParam::FrictionScale,
        AdaptParam::HipGainScale,
        AdaptParam::HipDelayS,
        AdaptParam::MassScale,
        AdaptParam::KneeSpringScale,
    ];

    /// The parameters fitted by default, in the order of estimates and singular values.
    pub const DEFAULT: [AdaptParam; 4] =
        [AdaptParam::FrictionScale, AdaptParam::HipGainScale, AdaptParam::HipDelayS, AdaptParam::MassScale];

    /// Its name in settings and documents.
    pub fn name(self) -> &'static str {
        match self {
            AdaptParam::FrictionScale => "friction_scale",
            AdaptParam::HipGainScale => "hip_gain_scale",
            AdaptParam::HipDelayS => "hip_delay_s",
            AdaptParam::MassScale => "mass_scale",
            AdaptParam::KneeSpringScale => "knee_spring_scale",
        }
    }

    /// A typical change, in its unit: the fit's unit of this parameter (0.1 for a factor,
    /// 10 ms for the delay).
    pub fn typical(self) -> f64 {
        match self {
            AdaptParam::HipDelayS => 0.01,
            _ => 0.1,
        }
    }

    /// The range the estimate is kept in, in its unit.
    pub fn bounds(self) -> (f64, f64) {
        match self {
            AdaptParam::FrictionScale => (0.3, 2.0),
            AdaptParam::HipGainScale => (0.3, 2.0),
            AdaptParam::HipDelayS => (0.0, 0.1),
            AdaptParam::MassScale => (0.6, 1.5),
            AdaptParam::KneeSpringScale => (0.5, 1.5),
        }
    }

    /// Its value on `nominal` (1 for a factor).
    fn nominal(self, nominal: &RobotParams) -> f64 {
        match self {
            AdaptParam::HipDelayS => nominal.hip.delay_s,
            _ => 1.0,
        }
    }

    /// Applies value `v` to `p`, a copy of the nominal robot.
    fn apply(self, v: f64, p: &mut RobotParams) {
        match self {
            AdaptParam::FrictionScale => {
                p.ground.mu_stick *= v;
                p.ground.mu_slide *= v;
            }
            AdaptParam::HipGainScale => {
                p.hip.kp *= v;
                p.hip.kd *= v;
            }
            AdaptParam::HipDelayS => p.hip.delay_s = v,
            AdaptParam::MassScale => {
                let m = &mut p.mass;
                m.mb *= v;
                m.m1 *= v;
                m.m2 *= v;
                m.i1 = m.i1.map(|i| i * v);
                m.i2 = m.i2.map(|i| i * v);
            }
            AdaptParam::KneeSpringScale => p.knee.k *= v,
        }
    }
}

/// Typical size of each entry of the state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` at a cycle's end
/// (m, rad, m/s, rad/s): a residual entry is the gap divided by it.
pub const RESIDUAL_SCALE: [f64; DIM] = [0.005, 0.005, 0.02, 0.02, 0.05, 0.05, 0.5, 0.5];

/// Mean squared residual per entry (in units of [`RESIDUAL_SCALE`]) below which a fit stops
/// iterating: a thousandth of a typical scale, RMS.
pub const CONVERGED: f64 = 1e-6;

/// Residual of one transition its re-simulation could not finish (the model refused the state
/// or the cycle), per entry.
const FAILED_RESIDUAL: f64 = 100.0;

/// The observation noise the controller is told its sensor has (the `[observation_noise]`
/// table of a `--adapt` file): one standard deviation per kind of quantity, as a variant's
/// `[noise]` gives it (without its seed: the controller knows the spread, not the draws).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNoise {
    /// On the hip's x and y, m.
    pub position_m: f64,
    /// On ẋ and ẏ, m/s.
    pub velocity_mps: f64,
    /// On θ1 and θ2, rad.
    pub angle_rad: f64,
    /// On θ̇1 and θ̇2, rad/s.
    pub rate_radps: f64,
}

impl SensorNoise {
    /// The standard deviation of each entry of the state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`, in
    /// its unit.
    pub fn sigma(&self) -> [f64; DIM] {
        model_predictive::state_sigma(self.position_m, self.velocity_mps, self.angle_rad, self.rate_radps)
    }

    /// Checks the spec; errors name the field (`adapt.observation_noise.angle_rad`).
    pub fn validate(&self) -> Result<(), CoreError> {
        self.validate_as("adapt.observation_noise")
    }

    /// Checks the spec as the table `table`; errors name the field (`TABLE.angle_rad`).
    pub fn validate_as(&self, table: &str) -> Result<(), CoreError> {
        for (field, v) in self.by_field() {
            check(&format!("{table}.{field}"), v, v.is_finite() && v > 0.0 && v <= 1.0, "must be in (0, 1]")?;
        }
        Ok(())
    }

    /// Each kind's standard deviation under its field's name.
    pub(crate) fn by_field(&self) -> [(&'static str, f64); 4] {
        [
            ("position_m", self.position_m),
            ("velocity_mps", self.velocity_mps),
            ("angle_rad", self.angle_rad),
            ("rate_radps", self.rate_radps),
        ]
    }
}

/// The covariance of a transition's residual (the re-simulated end minus the observed end), in
/// the state's units squared, where the observed start and the observed end each carry
/// independent Gaussian noise of standard deviation `sigma` per entry: the end's own `diag(σ²)`
/// plus the start's noise carried through the one-cycle map `map` (start state → end state,
/// `None` where the cycle fails) by the second-order divided-difference filter
/// ([`carried_covariance`], its square root `diag(σ)`).
pub fn propagated_covariance(
    start: &[f64; DIM],
    sigma: &[f64; DIM],
    map: impl FnMut(&[f64; DIM]) -> Option<[f64; DIM]>,
) -> SMatrix<f64, DIM, DIM> {
    let diag = |v: [f64; DIM]| SMatrix::<f64, DIM, DIM>::from_diagonal(&v.into());
    carried_covariance(start, &diag(*sigma), diag(sigma.map(|s| s * s)), map)
}

/// Planning robustly while the fit is young (the `[ensemble]` table of a `--adapt` file; every
/// key optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnsembleSettings {
    /// Robots drawn from the distribution `parameter` as members beside the current estimate
    /// (default 7; 0: no ensemble, the planner decides every cycle on the current estimate).
    pub members: usize,
    /// Seed of the draws: member `i` is robot `i` of this seed
    /// ([`RobotDistribution::sample`] around the nominal robot; default 0).
    pub seed: u64,
    /// Transitions the fit's window must hold before it can be confident (default 1).
    pub confident_cycles: usize,
    /// Mean squared residual per entry (in units of [`RESIDUAL_SCALE`]) at the fit's estimate
    /// at or below which the fit is confident (default 0.1: about a third of a typical scale
    /// per entry, RMS). Once confident, the controller plans on the fitted model until the
    /// episode ends.
    pub confident_residual: f64,
    /// With `observation_noise` told ([`AdaptSettings::observation_noise`]), the criterion in
    /// place of `confident_residual`: the mean squared residual per entry in units of each
    /// transition's propagated spread (its χ²/entries, each transition's residual whitened by
    /// its covariance, [`propagated_covariance`]) at or below which the fit is confident
    /// (default 2.5: χ² with 8 degrees of freedom, one transition's, is above 20.1 = 8 × 2.51
    /// with probability 1 %; a window of several transitions has a tighter 99 % point, 1.67
    /// per entry for four, so the bound also leaves room for the residuals' correlation
    /// between neighbouring transitions, which share an observation, and for the cycle's
    /// nonlinearity over the noise's scale).
    #[serde(skip_serializing_if = "is_default_confident_noise")]
    pub confident_noise: f64,
    /// Cycles the ensemble decides at most in an episode: after that many the controller plans
    /// on the estimate for the rest of it, whatever the criterion says, so an episode's cost is
    /// bounded (default none: until the fit is confident, as measured in docs/robustness.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_cycles: Option<usize>,
    /// Cycles each first action is judged over, its own cycle included (default 0: by the
    /// depth-2 counts alone). On every member the action is played, then that member's own
    /// model-predictive controller (the controller's settings, planning on the member itself,
    /// as the controller will plan on its fit once confident) chooses the cycles after it; the
    /// action whose worst member survives the most of these cycles is played, ties broken by
    /// the depth-2 rule ([`ensemble_choice`]). The traps replayed in docs/robustness.md fail
    /// 4–6 cycles after the first action while its depth-2 counts look sound.
    pub rollout_cycles: usize,
    /// The robot distribution the members are drawn from, a distribution file's
    /// `[[parameter]]` tables (`[[ensemble.parameter]]`; default: the ranges of
    /// `examples/robots/distribution.toml`: masses ×0.9–1.1, knee spring ×0.8–1, friction
    /// ×0.7–1, hip gains ×0.7–1, hip delay 0–20 ms, each uniform).
    pub parameter: Vec<Parameter>,
}

impl Default for EnsembleSettings {
    fn default() -> Self {
        let scale = |keys: &[&str], lo: f64, hi: f64| Parameter {
            keys: keys.iter().map(|k| k.to_string()).collect(),
            scale: Some(Spread::Uniform([lo, hi])),
            value: None,
        };
        EnsembleSettings {
            members: 7,
            seed: 0,
            confident_cycles: 1,
            confident_residual: 0.1,
            confident_noise: DEFAULT_CONFIDENT_NOISE,
            max_cycles: None,
            rollout_cycles: 0,
            parameter: vec![
                scale(&["mass.mb", "mass.m1", "mass.m2", "mass.i1", "mass.i2"], 0.9, 1.1),
                scale(&["knee.k"], 0.8, 1.0),
                scale(&["ground.mu_stick", "ground.mu_slide"], 0.7, 1.0),
                scale(&["hip.kp", "hip.kd"], 0.7, 1.0),
                Parameter { keys: vec!["hip.delay_s".into()], scale: None, value: Some(Spread::Uniform([0.0, 0.02])) },
            ],
        }
    }
}

/// [`EnsembleSettings::confident_noise`]'s default.
const DEFAULT_CONFIDENT_NOISE: f64 = 2.5;

/// Whether `v` is [`EnsembleSettings::confident_noise`]'s default (left out of documents, so
/// those written before it existed keep their bytes).
fn is_default_confident_noise(v: &f64) -> bool {
    *v == DEFAULT_CONFIDENT_NOISE
}

impl EnsembleSettings {
    /// Checks the settings against `nominal` (the distribution's robots must be valid);
    /// errors name the field (`adapt.ensemble.members`).
    pub fn validate(&self, nominal: &RobotParams) -> Result<(), CoreError> {
        if self.members > 64 {
            return Err(CoreError::invalid("adapt.ensemble.members", self.members, "must be in 0..=64"));
        }
        if !(1..=50).contains(&self.confident_cycles) {
            return Err(CoreError::invalid(
                "adapt.ensemble.confident_cycles",
                self.confident_cycles,
                "must be in 1..=50 cycles",
            ));
        }
        if self.rollout_cycles > 50 {
            return Err(CoreError::invalid(
                "adapt.ensemble.rollout_cycles",
                self.rollout_cycles,
                "must be in 0..=50 cycles",
            ));
        }
        let r = self.confident_residual;
        check("adapt.ensemble.confident_residual", r, r.is_finite() && r >= 0.0, "must be finite and ≥ 0")?;
        let c = self.confident_noise;
        check("adapt.ensemble.confident_noise", c, c.is_finite() && c > 0.0, "must be finite and > 0")?;
        if let Some(m) = self.max_cycles {
            if !(1..=10_000).contains(&m) {
                return Err(CoreError::invalid(
                    "adapt.ensemble.max_cycles",
                    m,
                    "must be in 1..=10000 cycles (members = 0 turns the ensemble off)",
                ));
            }
        }
        if self.members > 0 {
            RobotDistribution { parameter: self.parameter.clone() }
                .validate(nominal)
                .map_err(|e| CoreError::invalid("adapt.ensemble.parameter", "…", &e.to_string()))?;
        }
        Ok(())
    }
}

/// How one ensemble member saw one first action: how many actions survived one more cycle after
/// it (`None` where its own cycle failed) and the hip's progress over it, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemberScore {
    /// Actions surviving the next cycle after it; `None`: the action's own cycle failed.
    pub survivors: Option<usize>,
    /// Progress of the hip over the action's cycle, m (0 where it failed).
    pub progress_m: f64,
}

impl MemberScore {
    /// Its value in the ensemble's rule: 0 for a failed cycle, else 1 + the survivors.
    fn value(&self) -> usize {
        self.survivors.map_or(0, |s| s + 1)
    }
}

/// The ensemble's choice from `scores` (one row per member, one score per action): the action
/// whose worst member's value is largest (0 for a failed cycle, else 1 + the actions surviving
/// one more cycle), then the largest sum of values over members, then the largest sum of
/// progress over the members where it survived; ties to the lower index.
pub fn ensemble_choice(scores: &[Vec<MemberScore>]) -> usize {
    ensemble_order(scores).first().copied().unwrap_or(0)
}

/// Every action's index, best first by [`ensemble_choice`]'s rule (ties to the lower index).
pub fn ensemble_order(scores: &[Vec<MemberScore>]) -> Vec<usize> {
    let n = scores.first().map_or(0, |r| r.len());
    let key = |a: usize| {
        let min = scores.iter().map(|r| r[a].value()).min().unwrap_or(0);
        let sum: usize = scores.iter().map(|r| r[a].value()).sum();
        let progress: f64 = scores.iter().filter(|r| r[a].survivors.is_some()).map(|r| r[a].progress_m).sum();
        (min, sum, progress)
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        (kb.0, kb.1).cmp(&(ka.0, ka.1)).then(kb.2.total_cmp(&ka.2)).then(a.cmp(&b))
    });
    order
}

/// The action of `order` (best first by the depth-2 rule, [`ensemble_order`]) whose worst
/// member's rollout value is largest, the earlier in `order` on ties. `value(member, action)`
/// is the cycles, of `horizon`, that `member` survives playing `action` and then its own
/// controller's choices ([`EnsembleSettings::rollout_cycles`]). Exact branch and bound: an
/// action's members are asked in turn only while it can still beat the best so far, and the
/// search stops once an action's worst member survives all `horizon` cycles.
pub fn rollout_choice<E>(
    order: &[usize],
    members: usize,
    horizon: usize,
    mut value: impl FnMut(usize, usize) -> Result<usize, E>,
) -> Result<usize, E> {
    let mut best: Option<(usize, usize)> = None; // (action, its worst member's value)
    for &a in order {
        let floor = best.map(|(_, v)| v);
        if floor.is_some_and(|f| f >= horizon) {
            break;
        }
        let mut worst = horizon;
        for m in 0..members {
            worst = worst.min(value(m, a)?);
            if floor.is_some_and(|f| worst <= f) {
                break;
            }
        }
        if floor.is_none_or(|f| worst > f) {
            best = Some((a, worst));
        }
    }
    Ok(best.map_or(0, |(a, _)| a))
}

/// How the controller adapts (a `--adapt` TOML file; every key optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptSettings {
    /// The parameters it fits (default: the four of [`AdaptParam::DEFAULT`]).
    pub parameters: Vec<AdaptParam>,
    /// Transitions the fit uses: the last `window` cycles (default 4).
    pub window: usize,
    /// Transitions it waits for before the first fit (default 1: it fits before the second
    /// cycle, from the first).
    pub min_cycles: usize,
    /// Levenberg–Marquardt iterations per decision at most, warm-started from the last
    /// estimate; a fit stops early once the window's mean squared residual per entry is below
    /// [`CONVERGED`] (default 6).
    pub iterations: usize,
    /// Weight of the prior toward the nominal robot, per typical change of a parameter
    /// (default 0.3).
    pub prior_weight: f64,
    /// Restart points of a fit, in typical changes of one parameter away from the nominal
    /// robot ([`AdaptParam::typical`]): where the window's mean squared residual per entry at
    /// the current estimate is above `restart_above`, the cost (prior included) is evaluated at
    /// the nominal robot and at each offset of each fitted parameter alone, and the
    /// Levenberg–Marquardt steps start from the cheapest of these and the current estimate
    /// (default −2.5, −1.25, 1.25, 2.5; `[]` never restarts).
    pub restarts: Vec<f64>,
    /// Mean squared residual per entry (in units of [`RESIDUAL_SCALE`]) above which a fit
    /// looks for a restart point (default 1: the gap is a typical scale per entry).
    pub restart_above: f64,
    /// Planning robustly while the fit is young ([`EnsembleSettings`]).
    pub ensemble: EnsembleSettings,
    /// The observation noise the controller is told its sensor has (default none). Told, each
    /// transition's residual is whitened by its covariance ([`propagated_covariance`] on the
    /// estimate of the moment it enters the window) in place of the division by
    /// [`RESIDUAL_SCALE`]: the fit is generalised least squares, its cost a χ², and
    /// `restart_above`, `prior_weight` and [`CONVERGED`] are in those units; the fit is
    /// confident by `ensemble.confident_noise`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observation_noise: Option<Box<SensorNoise>>,
}

impl Default for AdaptSettings {
    fn default() -> Self {
        AdaptSettings {
            parameters: AdaptParam::DEFAULT.to_vec(),
            window: 4,
            min_cycles: 1,
            iterations: 6,
            prior_weight: 0.3,
            restarts: vec![-2.5, -1.25, 1.25, 2.5],
            restart_above: 1.0,
            ensemble: EnsembleSettings::default(),
            observation_noise: None,
        }
    }
}

impl AdaptSettings {
    /// Checks the settings; errors name the field (`adapt.window`).
    pub fn validate(&self) -> Result<(), CoreError> {
        if self.parameters.is_empty() {
            return Err(CoreError::invalid("adapt.parameters", "[]", "name at least one parameter to fit"));
        }
        for (i, p) in self.parameters.iter().enumerate() {
            if self.parameters[..i].contains(p) {
                return Err(CoreError::invalid("adapt.parameters", p.name(), "is given twice"));
            }
        }
        if !(1..=50).contains(&self.window) {
            return Err(CoreError::invalid("adapt.window", self.window, "must be in 1..=50 cycles"));
        }
        if self.min_cycles == 0 || self.min_cycles > self.window {
            return Err(CoreError::invalid("adapt.min_cycles", self.min_cycles, "must be in 1..=adapt.window"));
        }
        if !(1..=20).contains(&self.iterations) {
            return Err(CoreError::invalid("adapt.iterations", self.iterations, "must be in 1..=20"));
        }
        let w = self.prior_weight;
        check("adapt.prior_weight", w, w.is_finite() && (0.0..=100.0).contains(&w), "must be in [0, 100]")?;
        if self.restarts.len() > 16 {
            return Err(CoreError::invalid("adapt.restarts", self.restarts.len(), "at most 16 offsets"));
        }
        for &o in &self.restarts {
            check("adapt.restarts", o, o.is_finite() && o.abs() <= 100.0, "offsets must be in [-100, 100]")?;
        }
        let t = self.restart_above;
        check("adapt.restart_above", t, t.is_finite() && t >= 0.0, "must be finite and ≥ 0")?;
        self.observation_noise.as_deref().map_or(Ok(()), SensorNoise::validate)
    }
}

/// One observed cycle: its start state, the frequency played, the state at its end.
#[derive(Debug, Clone)]
struct Transition {
    start: [f64; DIM],
    /// The frequency of the cycle before it, Hz (a lagging servo still follows it); `None` for
    /// the first cycle, which starts from the start pose.
    before_hz: Option<f64>,
    omega_hz: f64,
    end: [f64; DIM],
    /// With observation noise told, the inverse of the lower Cholesky factor of its residual's
    /// covariance ([`propagated_covariance`]): it whitens the residual.
    whiten: Option<SMatrix<f64, DIM, DIM>>,
}

/// One fit: what it found and how well the cycles inform it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fit {
    /// The cycle it was fitted before (0-based).
    pub cycle: usize,
    /// The estimate after it, one per fitted parameter, in their units.
    pub estimate: Vec<f64>,
    /// Sum of squared residuals of its transitions at the estimate (the prior left out; in
    /// units of [`RESIDUAL_SCALE`], or with observation noise told of each transition's
    /// propagated spread, a χ²).
    pub cost: f64,
    /// Singular values of the residuals' Jacobian at the estimate, largest first, per typical
    /// change of a parameter: a value near 0 is a direction the cycles do not inform.
    pub singular_values: Vec<f64>,
    /// The Jacobian's column norms, one per fitted parameter: how much each alone moves the
    /// residuals.
    pub sensitivity: Vec<f64>,
}

/// What the adapting controller was and did: its fitted parameters and every fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptRecord {
    /// Its settings.
    pub settings: AdaptSettings,
    /// The names of the fitted parameters, in the order of estimates.
    pub parameters: Vec<String>,
    /// The last estimate, in their units.
    pub estimate: Vec<f64>,
    /// Every fit, in order.
    pub fits: Vec<Fit>,
    /// Motor cycles re-simulated by the fits.
    pub cycles_simulated: u64,
    /// The cycles (0-based) whose action the ensemble chose, before the fit was confident.
    pub ensemble_cycles: Vec<usize>,
    /// Motor cycles the ensemble's members simulated.
    pub ensemble_cycles_simulated: u64,
}

/// The model-predictive controller whose model adapts to the cycles it observes.
pub struct Adaptive {
    inner: ModelPredictive,
    settings: AdaptSettings,
    nominal: RobotParams,
    terrain: Arc<Terrain>,
    estimate: Vec<f64>,
    window: Vec<Transition>,
    /// The state observed at the last decision, the frequency played before it (`None` at the
    /// start pose) and from it.
    last: Option<([f64; DIM], Option<f64>, f64)>,
    /// The frequency played last, Hz.
    played_hz: Option<f64>,
    noise: Option<(ChaCha8Rng, [Normal<f64>; DIM])>,
    fits: Vec<Fit>,
    cycles_simulated: u64,
    rhs_evals: u64,
    /// The ensemble's drawn members (the current estimate joins them at each decision).
    members: Vec<Robot>,
    /// Whether the fit has been confident this episode.
    confident: bool,
    /// Whether the last cycle's action was the ensemble's, and what its first member predicted.
    by_ensemble: Option<Option<[f64; DIM]>>,
    ensemble_cycles: Vec<usize>,
    /// The cycles the ensemble decided this episode ([`EnsembleSettings::max_cycles`]).
    episode_ensemble_cycles: usize,
    ensemble_work: DecisionWork,
}

impl Adaptive {
    /// A controller planning first on `nominal` over `terrain`, then on its fitted model.
    /// Observation noise in `settings.noise` reaches both the planner and the fit (the same
    /// draws the fixed-model controller makes).
    pub fn new(
        settings: MpcSettings,
        adapt: AdaptSettings,
        nominal: RobotParams,
        terrain: Terrain,
    ) -> Result<Self, CoreError> {
        adapt.validate()?;
        let nominal = nominal.resolved()?;
        adapt.ensemble.validate(&nominal)?;
        let dist = RobotDistribution { parameter: adapt.ensemble.parameter.clone() };
        let members = (0..adapt.ensemble.members as u64)
            .map(|i| Robot::new(with_tolerance(dist.sample(&nominal, adapt.ensemble.seed, i)?, settings.rtol)))
            .collect::<Result<Vec<_>, _>>()?;
        let noise = settings.noise.as_ref().map(|n| {
            let normal = n.sigma().map(|s| Normal::new(0.0, s).expect("a validated, finite sigma"));
            (ChaCha8Rng::seed_from_u64(n.seed), normal)
        });
        // The planner sees the noisy state this controller draws: its filter is told the spread.
        let told = settings.noise.as_ref().map(Noise::spread);
        let mut planner = MpcSettings { noise: None, ..settings };
        if let Some(f) = &mut planner.filter {
            f.sensor = f.sensor.take().or(told);
        }
        let inner = ModelPredictive::new(planner, nominal.clone(), terrain.clone())?;
        let estimate = adapt.parameters.iter().map(|p| p.nominal(&nominal)).collect();
        Ok(Adaptive {
            inner,
            settings: adapt,
            nominal,
            terrain: Arc::new(terrain),
            estimate,
            window: vec![],
            last: None,
            played_hz: None,
            noise,
            fits: vec![],
            cycles_simulated: 0,
            rhs_evals: 0,
            members,
            confident: false,
            by_ensemble: None,
            ensemble_cycles: vec![],
            episode_ensemble_cycles: 0,
            ensemble_work: DecisionWork::default(),
        })
    }

    /// The planner inside, on its current model.
    pub fn planner(&self) -> &ModelPredictive {
        &self.inner
    }

    /// The planner inside, to set what its model does not depend on (its lookahead map).
    pub fn planner_mut(&mut self) -> &mut ModelPredictive {
        &mut self.inner
    }

    /// The current estimate, one value per fitted parameter, in their units.
    pub fn estimate(&self) -> &[f64] {
        &self.estimate
    }

    /// The robot the estimate `theta` stands for: the nominal robot with each parameter applied.
    pub fn robot_of(&self, theta: &[f64]) -> RobotParams {
        let mut p = self.nominal.clone();
        for (param, &v) in self.settings.parameters.iter().zip(theta) {
            param.apply(v, &mut p);
        }
        p
    }

    /// Its settings, the estimate and every fit so far.
    pub fn record(&self) -> AdaptRecord {
        AdaptRecord {
            settings: self.settings.clone(),
            parameters: self.settings.parameters.iter().map(|p| p.name().to_string()).collect(),
            estimate: self.estimate.clone(),
            fits: self.fits.clone(),
            cycles_simulated: self.cycles_simulated,
            ensemble_cycles: self.ensemble_cycles.clone(),
            ensemble_cycles_simulated: self.ensemble_work.cycles_simulated,
        }
    }

    /// What the controller predicted for the end of the cycle it last decided: the planner's
    /// prediction ([`ModelPredictive::prediction`]), or where the ensemble chose, its first
    /// member's (the current estimate).
    pub fn prediction(&self) -> Option<&[f64; DIM]> {
        match &self.by_ensemble {
            Some(p) => p.as_ref(),
            None => self.inner.prediction(),
        }
    }

    /// The frequency of cycle `cycle`, Hz, from the observed state `y`: the window takes the
    /// cycle just ended, the model is re-fitted, and the planner decides on it.
    pub fn decide_hz(&mut self, cycle: usize, y: &[f64; DIM]) -> Result<f64, CoreError> {
        Ok(self.step(cycle, y, None)?.0)
    }

    /// The adapting controller as the shield of another policy's `proposed` action (an index
    /// into `actions_hz`): the window and the fit advance as in [`Adaptive::decide_hz`]; while
    /// the ensemble would decide, it keeps `proposed` where the action's worst member does as
    /// well by the ensemble's first rule as the best action's (it survives its cycle and as many
    /// next actions), else plays the ensemble's choice; once the fit is confident the planner
    /// judges `proposed` on the fitted model ([`ModelPredictive::shield`]). Returns the action
    /// played and whether it overrode `proposed`.
    pub fn shield(&mut self, cycle: usize, y: &[f64; DIM], proposed: usize) -> Result<(usize, bool), CoreError> {
        let (omega_hz, overridden) = self.step(cycle, y, Some(proposed))?;
        let a = self.inner.settings().actions_hz.iter().position(|&h| h == omega_hz);
        Ok((a.expect("the planner plays one of its actions"), overridden))
    }

    /// One cycle's frequency, Hz, from the observed `y`: the controller's, or with `proposed`
    /// the shield's of that action; and whether the shield overrode it.
    fn step(&mut self, cycle: usize, y: &[f64; DIM], proposed: Option<usize>) -> Result<(f64, bool), CoreError> {
        let mut y = *y;
        if let Some((rng, normals)) = &mut self.noise {
            for (v, n) in y.iter_mut().zip(normals.iter()) {
                *v += n.sample(rng);
            }
        }
        if cycle == 0 {
            self.window.clear();
            (self.last, self.played_hz) = (None, None);
            (self.confident, self.by_ensemble) = (false, None);
            self.episode_ensemble_cycles = 0;
        }
        if let Some((start, before_hz, omega_hz)) = self.last.take() {
            let whiten = match self.settings.observation_noise.as_deref().map(SensorNoise::sigma) {
                Some(sigma) => Some(self.whitening(&start, before_hz, omega_hz, &sigma)?),
                None => None,
            };
            self.window.push(Transition { start, before_hz, omega_hz, end: y, whiten });
            if self.window.len() > self.settings.window {
                self.window.remove(0);
            }
        }
        if self.window.len() >= self.settings.min_cycles {
            let before = self.estimate.clone();
            self.fit(cycle)?;
            if self.estimate != before {
                self.inner.set_model(self.robot_of(&self.estimate))?;
            }
        }
        if !self.confident {
            let capped = self.settings.ensemble.max_cycles.is_some_and(|m| self.episode_ensemble_cycles >= m);
            self.confident = capped || self.is_confident();
        }
        if let (Some(_), Some(hz)) = (self.by_ensemble.take(), self.played_hz) {
            self.inner.played_elsewhere(hz);
        }
        let mut overridden = false;
        let omega_hz = if self.confident || self.members.is_empty() {
            match proposed {
                Some(p) => {
                    let (a, over) = self.inner.shield(cycle, &y, p)?;
                    overridden = over;
                    self.inner.settings().actions_hz[a]
                }
                None => self.inner.decide_hz(cycle, &y)?,
            }
        } else {
            // The ensemble plans from the planner's filtered state, and the filter sees the cycle.
            let planned = self.inner.estimate(cycle, &y)?;
            let (a, predicted) = self.ensemble_decide(cycle, &planned, proposed)?;
            overridden = proposed.is_some_and(|p| p != a);
            self.by_ensemble = Some(predicted);
            self.ensemble_cycles.push(cycle);
            self.episode_ensemble_cycles += 1;
            self.inner.settings().actions_hz[a]
        };
        // The first cycle starts from the start pose (θ̇1 set by its frequency): it is
        // re-simulated from that pose. A decision mid-run with nothing played before it does
        // not know the servo's last command and does not enter the window.
        self.last = match (cycle, self.played_hz) {
            (0, _) => Some((y, None, omega_hz)),
            (_, Some(before)) => Some((y, Some(before), omega_hz)),
            (_, None) => None,
        };
        self.played_hz = Some(omega_hz);
        Ok((omega_hz, overridden))
    }

    /// Whether the last fit is confident: its window holds at least `confident_cycles`
    /// transitions and its mean squared residual per entry is at most `confident_residual`
    /// (with observation noise told, `confident_noise` in units of the propagated spread).
    fn is_confident(&self) -> bool {
        let e = &self.settings.ensemble;
        let n = self.window.len();
        let bound = match self.settings.observation_noise {
            Some(_) => e.confident_noise,
            None => e.confident_residual,
        };
        match self.fits.last() {
            Some(f) => n >= e.confident_cycles && f.cost <= bound * (DIM * n) as f64,
            None => false,
        }
    }

    /// The whitening of a transition's residual (from the observed `start`, told `before_hz`,
    /// at `omega_hz`) under noise `sigma` per entry: the inverse of the lower Cholesky factor of
    /// its [`propagated_covariance`], the one-cycle map that of the current estimate's robot
    /// (the residual's own map, [`cycle_end`]); the end's noise alone (`diag(1/σ)`) where the
    /// covariance has no factor.
    fn whitening(
        &mut self,
        start: &[f64; DIM],
        before_hz: Option<f64>,
        omega_hz: f64,
        sigma: &[f64; DIM],
    ) -> Result<SMatrix<f64, DIM, DIM>, CoreError> {
        let robot = Robot::new(self.robot_of(&self.estimate))?;
        let mut work = DecisionWork::default();
        let terrain = Arc::clone(&self.terrain);
        let cov =
            propagated_covariance(start, sigma, |x| cycle_end(&robot, &terrain, x, before_hz, omega_hz, &mut work));
        self.cycles_simulated += work.cycles_simulated;
        self.rhs_evals += work.rhs_evals;
        let identity = SMatrix::<f64, DIM, DIM>::identity();
        Ok(cov
            .cholesky()
            .and_then(|c| c.l().solve_lower_triangular(&identity))
            .unwrap_or_else(|| SMatrix::from_diagonal(&sigma.map(|s| 1.0 / s).into())))
    }

    /// The ensemble's action from the observed state `y` at cycle `cycle` and the state its
    /// first member (the current estimate's robot) predicts after it (`None` where that cycle
    /// fails). Every member (the estimate first, then the drawn ones) starts as the planner does
    /// (the start pose at cycle 0, else resumed at `y` told the last frequency) over the
    /// planner's view of the ground and scores every first action by its depth-2 counts
    /// ([`ensemble_order`]); with `rollout_cycles` > 0 the actions are then judged by the
    /// members' rollouts ([`rollout_choice`]).
    fn ensemble_decide(
        &mut self,
        cycle: usize,
        y: &[f64; DIM],
        proposed: Option<usize>,
    ) -> Result<(usize, Option<[f64; DIM]>), CoreError> {
        let view = self.inner.view(y[0])?;
        let settings = self.inner.settings().clone();
        let hz = settings.actions_hz.clone();
        let estimate = Robot::new(with_tolerance(self.robot_of(&self.estimate), settings.rtol))?;
        let robots: Vec<&Robot> = std::iter::once(&estimate).chain(&self.members).collect();
        let opts = SimOptions::default();
        let mut work = DecisionWork::default();
        let (mut scores, mut firsts) = (vec![], vec![]);
        for &robot in &robots {
            let start = if cycle == 0 {
                Episode::new(robot, &*view, start_of(robot, &view, y), opts)
            } else {
                Episode::resume(robot, &*view, *y, opts).and_then(|mut ep| {
                    if let Some(hz) = self.played_hz {
                        ep.set_previous_cycle(hz)?;
                    }
                    Ok(ep)
                })
            };
            let Ok(start) = start else {
                scores.push(vec![MemberScore { survivors: None, progress_m: 0.0 }; hz.len()]);
                firsts.push(vec![None; hz.len()]);
                continue;
            };
            let (mut row, mut after) = (vec![], vec![]);
            for &w in &hz {
                let first = step(&start, w, &mut work);
                row.push(match &first {
                    Some(first) => MemberScore {
                        survivors: Some(hz.iter().filter(|&&w2| step(first, w2, &mut work).is_some()).count()),
                        progress_m: first.distance() - start.distance(),
                    },
                    None => MemberScore { survivors: None, progress_m: 0.0 },
                });
                after.push(first);
            }
            scores.push(row);
            firsts.push(after);
        }
        let order = ensemble_order(&scores);
        let horizon = self.settings.ensemble.rollout_cycles;
        let worst = |a: usize| scores.iter().map(|r| r[a].value()).min().unwrap_or(0);
        let a = if let Some(p) = proposed.filter(|&p| p < hz.len() && worst(p) >= worst(order[0])) {
            // A shield keeps an action whose worst member does as well as the best's.
            p
        } else if horizon == 0 {
            order[0]
        } else {
            rollout_choice(&order, robots.len(), horizon, |m, a| {
                rollout(&settings, robots[m], &view, firsts[m][a].as_ref(), hz[a], cycle, horizon, &mut work)
            })?
        };
        let predicted = firsts[0][a].as_ref().map(|e| *e.state());
        self.ensemble_work.cycles_simulated += work.cycles_simulated;
        self.ensemble_work.rhs_evals += work.rhs_evals;
        Ok((a, predicted))
    }

    /// The residuals of the window on the robot of estimate `theta`, each transition's eight
    /// entries in turn.
    fn residuals(&mut self, theta: &[f64]) -> Result<DVector<f64>, CoreError> {
        let robot = Robot::new(self.robot_of(theta))?;
        let mut r = DVector::zeros(DIM * self.window.len());
        let mut work = DecisionWork::default();
        for (k, tr) in self.window.iter().enumerate() {
            let end = cycle_end(&robot, &self.terrain, &tr.start, tr.before_hz, tr.omega_hz, &mut work);
            let whitened = match (&end, &tr.whiten) {
                (Some(e), Some(w)) => {
                    Some(w * (SMatrix::<f64, DIM, 1>::from(*e) - SMatrix::<f64, DIM, 1>::from(tr.end)))
                }
                _ => None,
            };
            for i in 0..DIM {
                r[k * DIM + i] = match (end, whitened) {
                    (Some(_), Some(z)) => z[i],
                    (Some(e), None) => (e[i] - tr.end[i]) / RESIDUAL_SCALE[i],
                    (None, _) => FAILED_RESIDUAL,
                };
            }
        }
        self.cycles_simulated += work.cycles_simulated;
        self.rhs_evals += work.rhs_evals;
        Ok(r)
    }

    /// The restart points of a fit: the nominal robot `prior`, then each fitted parameter
    /// alone at each offset of `restarts` (in typical changes, kept in its bounds), in order.
    fn restart_points(&self, prior: &DVector<f64>) -> Vec<DVector<f64>> {
        let mut points = vec![prior.clone()];
        for (i, p) in self.settings.parameters.iter().enumerate() {
            let (lo, hi) = p.bounds();
            for &o in &self.settings.restarts {
                let mut t = prior.clone();
                t[i] = (prior[i] + o * p.typical()).clamp(lo, hi);
                if !points.contains(&t) {
                    points.push(t);
                }
            }
        }
        points
    }

    /// Levenberg–Marquardt on the window from the current estimate (or a restart point), by the
    /// core's fitter ([`LeastSquares`]); records the fit.
    fn fit(&mut self, cycle: usize) -> Result<(), CoreError> {
        let params = self.settings.parameters.clone();
        let n = params.len();
        let typical: Vec<f64> = params.iter().map(|p| p.typical()).collect();
        let prior = DVector::from_iterator(n, params.iter().map(|p| p.nominal(&self.nominal)));
        let fitter = LeastSquares {
            scale: typical.clone(),
            lower: params.iter().map(|p| p.bounds().0).collect(),
            upper: params.iter().map(|p| p.bounds().1).collect(),
            // A step of a tenth of a typical change (taken inward at the upper bound).
            step_abs: typical.iter().map(|t| 0.1 * t).collect(),
            step_rel: vec![0.0; n],
            iterations: self.settings.iterations,
            converged: CONVERGED * (DIM * self.window.len()) as f64,
            ftol: 0.0,
            xtol: 0.0,
            prior: Some(Prior { weight: self.settings.prior_weight, centre: prior.as_slice().to_vec() }),
            restarts: self.restart_points(&prior).iter().map(|t| t.as_slice().to_vec()).collect(),
            restart_above: self.settings.restart_above,
        };
        let estimate = self.estimate.clone();
        let solution = fitter.minimize(&estimate, |theta| self.residuals(theta))?;
        let mut sv: Vec<f64> = solution.jacobian.clone().svd(false, false).singular_values.iter().copied().collect();
        sv.sort_by(|a, b| b.total_cmp(a));
        self.estimate = solution.x;
        self.fits.push(Fit {
            cycle,
            estimate: self.estimate.clone(),
            cost: solution.cost,
            singular_values: sv,
            sensitivity: solution.jacobian.column_iter().map(|c| c.norm()).collect(),
        });
        Ok(())
    }
}

/// The state after one cycle at `omega_hz` Hz of `robot` over `terrain` from the observed
/// `start`: resumed there, told the cycle before's `before_hz`, or with `before_hz` `None` from
/// the start pose read off `start` ([`start_of`]); `None` where it fails. A cycle simulated is
/// counted in `work`.
pub(super) fn cycle_end(
    robot: &Robot,
    terrain: &Terrain,
    start: &[f64; DIM],
    before_hz: Option<f64>,
    omega_hz: f64,
    work: &mut DecisionWork,
) -> Option<[f64; DIM]> {
    let episode = match before_hz {
        Some(_) => Episode::resume(robot, terrain, *start, SimOptions::default()),
        None => Episode::new(robot, terrain, start_of(robot, terrain, start), SimOptions::default()),
    };
    let mut ep = episode.ok()?;
    let told = before_hz.is_none_or(|hz| ep.set_previous_cycle(hz).is_ok());
    let ok = told && ep.advance(omega_hz).is_ok();
    work.cycles_simulated += 1;
    work.rhs_evals += ep.counters().rhs_evals;
    ok.then(|| *ep.state())
}

/// One cycle at `omega_hz` Hz after `e`, its work counted in `work`: the episode after it, or
/// `None` where it failed.
fn step<'a>(
    e: &Episode<&'a Robot, &'a Terrain>,
    omega_hz: f64,
    work: &mut DecisionWork,
) -> Option<Episode<&'a Robot, &'a Terrain>> {
    let mut e = e.clone();
    let rhs = e.counters().rhs_evals;
    let ok = e.advance(omega_hz).is_ok() && !e.is_over();
    work.cycles_simulated += 1;
    work.rhs_evals += e.counters().rhs_evals - rhs;
    ok.then_some(e)
}

/// Cycles, of `horizon`, that member `robot` survives from cycle `cycle` playing an action of
/// `action_hz` Hz (`first`: the episode after it, `None` where it failed) and then the choices
/// of its own model-predictive controller (`settings` without noise, planning on `robot` over
/// `view`, told the action played): 0 where the action's cycle failed, else 1 + the cycles
/// after it survived (a state the controller or the member cannot resume ends it). Its work is
/// counted in `work`.
#[allow(clippy::too_many_arguments)]
fn rollout(
    settings: &MpcSettings,
    robot: &Robot,
    view: &Terrain,
    first: Option<&Episode<&Robot, &Terrain>>,
    action_hz: f64,
    cycle: usize,
    horizon: usize,
    work: &mut DecisionWork,
) -> Result<usize, CoreError> {
    let Some(first) = first else { return Ok(0) };
    if horizon <= 1 {
        return Ok(1);
    }
    // The member resumed where the planner's own model will resume, so its kept tree predicts
    // the member's cycles to the bit and is reused.
    let Ok(mut ep) = Episode::resume(robot, view, *first.state(), SimOptions::default())
        .and_then(|mut ep| ep.set_previous_cycle(action_hz).map(|_| ep))
    else {
        return Ok(1);
    };
    let mut planner =
        ModelPredictive::new(MpcSettings { noise: None, ..settings.clone() }, robot.params().clone(), view.clone())?;
    planner.played_elsewhere(action_hz);
    let mut survived = 1;
    while survived < horizon {
        let Ok(w) = planner.decide_hz(cycle + survived, ep.state()) else { break };
        let rhs = ep.counters().rhs_evals;
        let ok = ep.advance(w).is_ok() && !ep.is_over();
        work.cycles_simulated += 1;
        work.rhs_evals += ep.counters().rhs_evals - rhs;
        if !ok {
            break;
        }
        survived += 1;
    }
    let w = Policy::work(&planner);
    work.cycles_simulated += w.cycles_simulated;
    work.rhs_evals += w.rhs_evals;
    Ok(survived)
}

/// `p` with the planner's lookahead tolerance `rtol` applied as [`ModelPredictive::new`] does.
fn with_tolerance(mut p: RobotParams, rtol: Option<f64>) -> RobotParams {
    if let Some(r) = rtol {
        p.solver.atol *= r / p.solver.rtol;
        p.solver.rtol = r;
    }
    p
}

/// The start of an episode whose first observed state is `y` over `terrain` on `robot`: the
/// model-predictive controller's own reading of the start pose (`y0` above the ground at the
/// hip, `ẋ0`).
fn start_of(robot: &Robot, terrain: &Terrain, y: &[f64; DIM]) -> Start {
    let base = terrain.height(0.0) + robot.model().l_nom;
    Start { y0: (y[1] - base).max(1e-6), xdot0: y[4].clamp(-10.0, 10.0) }
}

impl Policy for Adaptive {
    /// The frequency of [`Adaptive::decide_hz`] from the view's state; like
    /// [`ModelPredictive`], it never reads the plant's robot.
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        self.decide_hz(view.cycle, view.state)
    }

    fn max_cycles(&self) -> Option<usize> {
        None
    }

    /// The planner's lookahead work plus the fits' re-simulations and the ensemble's cycles.
    fn work(&self) -> DecisionWork {
        let w = self.inner.work();
        DecisionWork {
            cycles_simulated: w.cycles_simulated + self.cycles_simulated + self.ensemble_work.cycles_simulated,
            rhs_evals: w.rhs_evals + self.rhs_evals + self.ensemble_work.rhs_evals,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_PRESET;
    use crate::policy::{FilterSettings, Noise};
    use crate::sim::Start;

    /// Without the ensemble: these tests are of the fit (the ensemble's own tests are below).
    fn no_ensemble() -> EnsembleSettings {
        EnsembleSettings { members: 0, ..EnsembleSettings::default() }
    }

    /// Plays the adapting controller (fitting only `params`) on `plant` for `cycles` cycles.
    fn play(plant: &RobotParams, params: Vec<AdaptParam>, cycles: usize) -> (crate::SimResult, Adaptive) {
        let adapt =
            AdaptSettings { parameters: params, iterations: 3, ensemble: no_ensemble(), ..AdaptSettings::default() };
        play_with(plant, adapt, cycles)
    }

    /// Plays the adapting controller of settings `adapt` on `plant` for `cycles` cycles.
    fn play_with(plant: &RobotParams, adapt: AdaptSettings, cycles: usize) -> (crate::SimResult, Adaptive) {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let terrain = Terrain::flat();
        let mpc = MpcSettings { depth: 2, ..MpcSettings::default() };
        let mut c = Adaptive::new(mpc, adapt, nominal, terrain.clone()).unwrap();
        let robot = Robot::new(plant.clone()).unwrap();
        let r =
            super::super::play(&mut c, &robot, &terrain, &Start::default(), &SimOptions::default(), cycles).unwrap();
        (r, c)
    }

    #[test]
    fn the_ensembles_cycles_reach_the_planners_filter() {
        // Noise drawn here, its spread told to the planner's filter; the ensemble decides the
        // first three cycles. The next three, the planner's first included, plan from a fused
        // estimate (not the observation, which a restart would give) near the truth (not a
        // stale cycle's).
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let terrain = Terrain::flat();
        let sensor = SensorNoise { position_m: 0.002, velocity_mps: 0.02, angle_rad: 0.0175, rate_radps: 0.175 };
        let filter = FilterSettings { sensor: Some(sensor.clone()), ..FilterSettings::default() };
        let mpc = MpcSettings { depth: 2, filter: Some(filter), ..MpcSettings::default() };
        let ensemble = EnsembleSettings { members: 2, max_cycles: Some(3), ..EnsembleSettings::default() };
        let adapt = AdaptSettings { iterations: 2, ensemble, ..AdaptSettings::default() };
        let mut c = Adaptive::new(mpc, adapt, nominal.clone(), terrain.clone()).unwrap();
        let robot = Robot::new(nominal).unwrap();
        let mut ep = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        let sigma = sensor.sigma();
        let normals = sigma.map(|s| Normal::new(0.0, s).unwrap());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for k in 0..4 {
            let truth = *ep.state();
            let mut y = truth;
            for (v, n) in y.iter_mut().zip(&normals) {
                *v += n.sample(&mut rng);
            }
            let w = c.decide_hz(k, &y).unwrap();
            let planned = *c.planner().planned_from().unwrap();
            if k == 0 {
                assert_eq!(planned, y, "the first cycle starts from the observation");
            } else {
                assert_ne!(planned, y, "cycle {k}: planned from the observation (the filter restarted)");
                let off = (0..DIM).map(|i| ((planned[i] - truth[i]) / sigma[i]).powi(2)).sum::<f64>() / DIM as f64;
                assert!(off.sqrt() < 3.0, "cycle {k}: {:.1} σ from the truth", off.sqrt());
            }
            ep.advance(w).unwrap();
        }
        assert_eq!(c.record().ensemble_cycles, vec![0, 1, 2]);
    }

    #[test]
    fn it_recovers_weaker_hip_gains_from_the_cycles() {
        let mut plant = RobotParams::preset(DEFAULT_PRESET).unwrap();
        plant.hip.kp *= 0.7;
        plant.hip.kd *= 0.7;
        let (r, c) = play(&plant, vec![AdaptParam::HipGainScale], 8);
        assert_eq!(r.outcome.cycles_completed, 8, "{:?}", r.outcome);
        let est = c.estimate()[0];
        assert!((est - 0.7).abs() < 0.05, "hip gain scale {est}, fits {:?}", c.record().fits);
        // Its planner now plans on the fitted robot.
        assert!((c.planner().model().params().hip.kp / 15.0 - est).abs() < 1e-9);
    }

    #[test]
    fn as_a_shield_it_keeps_what_the_ensemble_or_the_fit_finds_safe_and_fits_the_robot() {
        let mut plant = RobotParams::preset(DEFAULT_PRESET).unwrap();
        plant.hip.kp *= 0.7;
        plant.hip.kd *= 0.7;
        let adapt = AdaptSettings { parameters: vec![AdaptParam::HipGainScale], iterations: 3, ..Default::default() };
        let (terrain, depth) = (Terrain::three_steps(0.02).unwrap(), 2);
        let mpc = MpcSettings { depth, ..MpcSettings::default() };
        let mut c = Adaptive::new(mpc, adapt, RobotParams::preset(DEFAULT_PRESET).unwrap(), terrain.clone()).unwrap();
        let robot = Robot::new(plant).unwrap();
        let mut ep = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        let (proposed, mut by_fit) = (0, 0);
        let mut overridden = vec![];
        for k in 0..12 {
            let (a, over) = c.shield(k, ep.state(), proposed).unwrap();
            assert_eq!(over, a != proposed, "cycle {k}");
            if over {
                overridden.push(k);
            }
            if !c.record().ensemble_cycles.contains(&k) {
                // Judged on the model fitted so far: kept where it has a way on, else the least
                // change that has one.
                by_fit += 1;
                let way_on = c.planner_mut().survives(proposed).unwrap() == depth;
                assert!(!(way_on && over), "cycle {k}: overrode an action with a way on");
                if over {
                    assert_eq!(c.planner_mut().survives(a).unwrap(), depth, "cycle {k}");
                }
            }
            ep.advance(c.planner().settings().actions_hz[a]).unwrap();
            assert!(!ep.is_over(), "cycle {k}");
        }
        let ensemble = c.record().ensemble_cycles;
        assert!(ensemble.first() == Some(&0) && by_fit > 0, "ensemble {ensemble:?}, {by_fit} judged on the fit");
        assert!(!overridden.is_empty(), "the case must need the shield");
        let est = c.estimate()[0];
        assert!((est - 0.7).abs() < 0.05, "hip gain scale {est}");
        assert!((c.planner().model().params().hip.kp / 15.0 - est).abs() < 1e-9);
    }

    #[test]
    fn a_softer_knee_spring_is_found_without_a_prior_and_is_the_least_informed_parameter() {
        let mut plant = RobotParams::preset(DEFAULT_PRESET).unwrap();
        plant.knee.k *= 0.8;
        // All five: the cycles barely see the knee spring, so it stays near the prior's 1.
        let (r, c) = play(&plant, AdaptParam::ALL.to_vec(), 8);
        assert_eq!(r.outcome.cycles_completed, 8, "{:?}", r.outcome);
        let fit = c.record().fits.last().unwrap().clone();
        let largest = fit.singular_values[0];
        assert!(fit.sensitivity[4] > 0.0 && fit.sensitivity[4] < 0.01 * largest, "{fit:?}");
        assert!(fit.estimate[4] < 1.0, "{fit:?}");
        // The knee alone, with no prior: its gap is still the only one, and the fit finds it.
        let adapt = AdaptSettings {
            parameters: vec![AdaptParam::KneeSpringScale],
            prior_weight: 0.0,
            iterations: 6,
            ensemble: no_ensemble(),
            ..AdaptSettings::default()
        };
        let (_, c) = play_with(&plant, adapt, 8);
        let est = c.estimate()[0];
        assert!((est - 0.8).abs() < 0.02, "knee spring scale {est}, fits {:?}", c.record().fits);
        assert!((c.planner().model().params().knee.k / 600.0 - est).abs() < 1e-9);
    }

    #[test]
    fn it_recovers_a_20_ms_delay_from_its_first_cycles() {
        let mut plant = RobotParams::preset(DEFAULT_PRESET).unwrap();
        plant.hip.delay_s = 0.02;
        let (r, c) = play(&plant, AdaptParam::DEFAULT.to_vec(), 4);
        assert_eq!(r.outcome.cycles_completed, 4, "{:?}", r.outcome);
        let fits = c.record().fits;
        // The first fit comes before the second cycle, from the first one (the start pose
        // re-simulated), and all four parameters are fitted.
        assert_eq!(fits[0].cycle, 1, "{fits:?}");
        let est = c.estimate();
        assert!((est[2] - 0.02).abs() < 0.002, "delay {} s, fits {fits:?}", est[2]);
        assert!((est[1] - 1.0).abs() < 0.05 && (est[0] - 1.0).abs() < 0.05, "{est:?}");
    }

    /// The controller after `cycles` cycles of `plant` on flat ground, its window full.
    fn observed(plant: &RobotParams, adapt: AdaptSettings, cycles: usize) -> Adaptive {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let mpc = MpcSettings { depth: 1, ..MpcSettings::default() };
        let fixed = AdaptSettings { min_cycles: adapt.window, ensemble: no_ensemble(), ..adapt };
        let mut c = Adaptive::new(mpc, fixed, nominal, Terrain::flat()).unwrap();
        let robot = Robot::new(plant.clone()).unwrap();
        let flat = Terrain::flat();
        let mut ep = Episode::new(&robot, &flat, Start::default(), SimOptions::default()).unwrap();
        for k in 0..cycles {
            let w = c.decide_hz(k, ep.state()).unwrap();
            ep.advance(w).unwrap();
        }
        c
    }

    #[test]
    fn a_fit_far_off_restarts_nearer_the_robot() {
        let mut plant = RobotParams::preset(DEFAULT_PRESET).unwrap();
        plant.hip.kp *= 0.7;
        plant.hip.kd *= 0.7;
        // One iteration from gains twice the nominal: without restarts it stays off (0.96 on
        // this build), with them it starts from a point of the grid and ends near 0.7.
        let fit_from_far = |restarts: Vec<f64>| {
            let adapt = AdaptSettings {
                parameters: vec![AdaptParam::HipGainScale],
                window: 3,
                iterations: 1,
                restarts,
                ..AdaptSettings::default()
            };
            let mut c = observed(&plant, adapt, 4);
            assert_eq!(c.window.len(), 3);
            c.estimate = vec![2.0];
            c.fit(3).unwrap();
            c.estimate[0]
        };
        let (without, with) = (fit_from_far(vec![]), fit_from_far(AdaptSettings::default().restarts));
        assert!((with - 0.7).abs() < 0.05, "{with}");
        assert!((without - 0.7).abs() > 0.15, "{without}");
    }

    #[test]
    fn restart_points_are_the_nominal_robot_and_each_parameter_alone_in_its_bounds() {
        let adapt = AdaptSettings { restarts: vec![-2.5, 1.25, 20.0], ..AdaptSettings::default() };
        let c =
            Adaptive::new(MpcSettings::default(), adapt, RobotParams::preset(DEFAULT_PRESET).unwrap(), Terrain::flat())
                .unwrap();
        let prior = DVector::from_column_slice(&[1.0, 1.0, 0.0, 1.0]);
        let points: Vec<Vec<f64>> = c.restart_points(&prior).iter().map(|p| p.as_slice().to_vec()).collect();
        assert_eq!(points[0], vec![1.0, 1.0, 0.0, 1.0]);
        // Friction at 0.75, 1.125 and its upper bound 2; the delay at 0 (the nominal point
        // again, left out), 12.5 ms and its bound 0.1 s.
        assert!(points.contains(&vec![0.75, 1.0, 0.0, 1.0]) && points.contains(&vec![2.0, 1.0, 0.0, 1.0]));
        assert!(points.contains(&vec![1.0, 1.0, 0.0125, 1.0]) && points.contains(&vec![1.0, 1.0, 0.1, 1.0]));
        assert!(points.contains(&vec![1.0, 1.0, 0.0, 0.75]) && points.contains(&vec![1.0, 1.0, 0.0, 1.5]));
        assert_eq!(points.len(), 1 + 3 + 3 + 2 + 3, "{points:?}");
    }

    #[test]
    fn on_the_robot_it_models_it_is_the_fixed_model_controller() {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let (r, c) = play(&nominal, AdaptParam::DEFAULT.to_vec(), 5);
        assert_eq!(c.estimate(), &[1.0, 1.0, 0.0, 1.0]);
        // Re-simulated from their observed starts the cycles are the plant's to rounding.
        assert!(c.record().fits.iter().all(|f| f.cost < 1e-9), "{:?}", c.record().fits);
        let terrain = Terrain::flat();
        let mut fixed =
            ModelPredictive::new(MpcSettings { depth: 2, ..MpcSettings::default() }, nominal.clone(), terrain.clone())
                .unwrap();
        let robot = Robot::new(nominal).unwrap();
        let f = super::super::play(&mut fixed, &robot, &terrain, &Start::default(), &SimOptions::default(), 5).unwrap();
        assert_eq!(r, f);
    }

    #[test]
    fn the_ensembles_rule_takes_the_best_worst_member_then_the_sum_then_progress() {
        let s = |survivors: Option<usize>, progress_m: f64| MemberScore { survivors, progress_m };
        // Action 0: many survivors on one member, none on the other; action 1: a few on both.
        let rows = vec![vec![s(Some(9), 0.1), s(Some(2), 0.0)], vec![s(Some(0), 0.3), s(Some(2), 0.0)]];
        assert_eq!(ensemble_choice(&rows), 1);
        // A failed cycle is worse than a cycle with no survivor after it.
        let rows = vec![vec![s(None, 0.0), s(Some(0), -0.1)], vec![s(Some(5), 0.2), s(Some(0), -0.1)]];
        assert_eq!(ensemble_choice(&rows), 1);
        // Equal worst members: the larger sum; equal sums: the larger progress, else the lower index.
        let rows = vec![vec![s(Some(3), 0.0), s(Some(3), 0.0)], vec![s(Some(3), 0.0), s(Some(4), 0.0)]];
        assert_eq!(ensemble_choice(&rows), 1);
        let rows = vec![vec![s(Some(3), 0.1), s(Some(3), 0.2), s(Some(3), 0.1)]];
        assert_eq!(ensemble_choice(&rows), 1);
        let rows = vec![vec![s(None, 0.0), s(None, 0.0)]];
        assert_eq!(ensemble_choice(&rows), 0);
    }

    /// Small ensemble settings: two drawn members, seed 3.
    fn small_ensemble() -> EnsembleSettings {
        EnsembleSettings { members: 2, seed: 3, ..EnsembleSettings::default() }
    }

    #[test]
    fn the_rollout_rule_is_the_best_worst_member_in_the_depth_2_order() {
        // Hand-made rollout values [member][action], horizon 8; the depth-2 order 2, 0, 1, 3.
        let values = [[3, 8, 5, 8], [8, 8, 5, 6], [8, 2, 5, 7]];
        let order = [2, 0, 1, 3];
        let mut asked = vec![];
        let a = rollout_choice(&order, 3, 8, |m, a| {
            asked.push((m, a));
            Ok::<_, ()>(values[m][a])
        })
        .unwrap();
        // Worst members: action 2 → 5, 0 → 3, 1 → 2, 3 → 6: action 3, though last in the order.
        assert_eq!(a, 3);
        // Branch and bound: action 0 stops at its first member (3 ≤ 5), action 1 at its third.
        assert_eq!(asked, vec![(0, 2), (1, 2), (2, 2), (0, 0), (0, 1), (1, 1), (2, 1), (0, 3), (1, 3), (2, 3)]);
        // Brute force over every table of values 0..=3 for two members and three actions, the
        // order 1, 2, 0: the earliest in the order of the largest worst member.
        let order = [1, 2, 0];
        for code in 0..4usize.pow(6) {
            let v = |m: usize, a: usize| (code / 4usize.pow((3 * m + a) as u32)) % 4;
            let worst = |a: usize| v(0, a).min(v(1, a));
            let best = order.iter().copied().fold(order[0], |b, a| if worst(a) > worst(b) { a } else { b });
            assert_eq!(rollout_choice(&order, 2, 3, |m, a| Ok::<_, ()>(v(m, a))), Ok(best), "table {code}");
        }
        // Every member survives the whole horizon with the first action: nothing else is asked.
        let mut n = 0;
        let a = rollout_choice(&order, 2, 3, |_, _| {
            n += 1;
            Ok::<_, ()>(3)
        });
        assert_eq!((a, n), (Ok(1), 2));
    }

    #[test]
    fn the_rollouts_are_each_members_own_controller_after_each_first_action() {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let hz = vec![1.9, 2.3, 2.7, 3.1, 3.3];
        let mpc = MpcSettings { actions_hz: hz.clone(), depth: 1, expand: 1, ..MpcSettings::default() };
        let horizon = 4;
        let ensemble = EnsembleSettings { rollout_cycles: horizon, ..small_ensemble() };
        let terrain = Terrain::flat();
        let start = Start { y0: 0.02, xdot0: 0.1 };
        let robot = Robot::new(nominal.clone()).unwrap();
        let y = *Episode::new(&robot, &terrain, start, SimOptions::default()).unwrap().state();
        let decide = |ensemble: EnsembleSettings| {
            let adapt = AdaptSettings { ensemble, ..AdaptSettings::default() };
            let mut c = Adaptive::new(mpc.clone(), adapt, nominal.clone(), terrain.clone()).unwrap();
            let hz = c.decide_hz(0, &y).unwrap();
            (hz, c.record().ensemble_cycles_simulated)
        };
        let (chosen, work) = decide(ensemble.clone());
        let (depth_2, depth_2_work) = decide(EnsembleSettings { rollout_cycles: 0, ..ensemble.clone() });
        // By hand: every member plays each first action from the start, then a controller of
        // its own planning on it chooses the rest, the member's episode continued.
        let dist = RobotDistribution { parameter: ensemble.parameter.clone() };
        let mut robots = vec![nominal.clone()];
        robots.extend((0..2).map(|i| dist.sample(&nominal, 3, i).unwrap()));
        let mut values = vec![]; // [member][action]: cycles survived of the horizon
        for p in &robots {
            let r = Robot::new(p.clone()).unwrap();
            let mut row = vec![];
            for &w in &hz {
                let mut ep = Episode::new(&r, &terrain, start, SimOptions::default()).unwrap();
                let mut own = ModelPredictive::new(mpc.clone(), p.clone(), terrain.clone()).unwrap();
                own.played_elsewhere(w);
                let mut survived = 0;
                let mut next = w;
                while survived < horizon && ep.advance(next).is_ok() && !ep.is_over() {
                    survived += 1;
                    next = own.decide_hz(survived, ep.state()).unwrap();
                }
                row.push(survived);
            }
            values.push(row);
        }
        let worst = |a: usize| values.iter().map(|v| v[a]).min().unwrap();
        let best_worst = (0..hz.len()).map(worst).max().unwrap();
        // The members' rollouts tell the actions apart, and the one played is among the best
        // worst members; where the depth-2 rule's choice is one of those, it is kept.
        assert!((0..hz.len()).any(|a| worst(a) != best_worst), "{values:?}");
        let a = hz.iter().position(|&w| w == chosen).unwrap();
        assert_eq!(worst(a), best_worst, "values {values:?}, chose {chosen} Hz");
        let d = hz.iter().position(|&w| w == depth_2).unwrap();
        if worst(d) == best_worst {
            assert_eq!(chosen, depth_2);
        }
        // The rollouts are work of the ensemble's.
        assert!(work > depth_2_work, "{work} ≤ {depth_2_work}");
    }

    #[test]
    fn the_ensembles_choice_is_the_brute_force_over_its_members() {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let hz = vec![1.9, 2.3, 2.7, 3.1, 3.3];
        let mpc = MpcSettings { actions_hz: hz.clone(), depth: 1, expand: 1, ..MpcSettings::default() };
        // The depth-2 counts alone (the rollouts' own test is above).
        let ensemble = EnsembleSettings { rollout_cycles: 0, ..small_ensemble() };
        let adapt = AdaptSettings { ensemble: ensemble.clone(), ..AdaptSettings::default() };
        let terrain = Terrain::flat();
        let start = Start { y0: 0.02, xdot0: 0.1 };
        let mut c = Adaptive::new(mpc, adapt, nominal.clone(), terrain.clone()).unwrap();
        let y = *Episode::new(&Robot::new(nominal.clone()).unwrap(), &terrain, start, SimOptions::default())
            .unwrap()
            .state();
        let chosen = c.decide_hz(0, &y).unwrap();
        assert_eq!(c.record().ensemble_cycles, vec![0]);
        // The members by hand: the nominal robot (the estimate before a fit), then robots 0 and 1
        // of seed 3 of the distribution.
        let dist = RobotDistribution { parameter: ensemble.parameter.clone() };
        let mut robots = vec![nominal.clone()];
        robots.extend((0..2).map(|i| dist.sample(&nominal, 3, i).unwrap()));
        fn survive<'a>(ep: &Episode<&'a Robot, &'a Terrain>, w: f64) -> Option<Episode<&'a Robot, &'a Terrain>> {
            let mut e = ep.clone();
            (e.advance(w).is_ok() && !e.is_over()).then_some(e)
        }
        // Every first action and every second one on every member.
        let mut values = vec![]; // [member][action]: 0 failed, else 1 + survivors
        let mut progress = vec![];
        for p in &robots {
            let r = Robot::new(p.clone()).unwrap();
            let ep = Episode::new(&r, &terrain, start, SimOptions::default()).unwrap();
            let firsts: Vec<_> = hz.iter().map(|&w| survive(&ep, w)).collect();
            values.push(
                firsts
                    .iter()
                    .map(|f| f.as_ref().map_or(0, |f| 1 + hz.iter().filter(|&&w| survive(f, w).is_some()).count()))
                    .collect::<Vec<_>>(),
            );
            progress.push(firsts.iter().map(|f| f.as_ref().map(|f| f.distance())).collect::<Vec<_>>());
        }
        // The members disagree somewhere, so the rule has something to decide.
        assert!(values.iter().any(|v| v != &values[0]), "{values:?}");
        let key = |a: usize| {
            let min = values.iter().map(|v| v[a]).min().unwrap();
            let sum: usize = values.iter().map(|v| v[a]).sum();
            let prog: f64 = progress.iter().filter_map(|p| p[a]).sum();
            (min, sum, prog)
        };
        let mut best = 0;
        for a in 0..hz.len() {
            let (k, b) = (key(a), key(best));
            if (k.0, k.1, k.2) > (b.0, b.1, b.2) {
                best = a;
            }
        }
        assert_eq!(chosen, hz[best], "values {values:?}");
        // Its prediction is the first member's (the estimate's) state after the chosen cycle.
        let r = Robot::new(nominal.clone()).unwrap();
        let ep = Episode::new(&r, &terrain, start, SimOptions::default()).unwrap();
        let after = survive(&ep, chosen).map(|e| *e.state());
        assert_eq!(c.prediction().copied(), after);
    }

    #[test]
    fn it_plans_on_the_fitted_model_once_the_fit_is_confident() {
        let mut plant = RobotParams::preset(DEFAULT_PRESET).unwrap();
        plant.hip.delay_s = 0.02;
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let terrain = Terrain::flat();
        let run = |ensemble: EnsembleSettings| {
            let adapt = AdaptSettings { ensemble, iterations: 3, ..AdaptSettings::default() };
            let mpc = MpcSettings { depth: 2, ..MpcSettings::default() };
            let mut c = Adaptive::new(mpc, adapt, nominal.clone(), terrain.clone()).unwrap();
            let robot = Robot::new(plant.clone()).unwrap();
            let r = super::super::play(&mut c, &robot, &terrain, &Start::default(), &SimOptions::default(), 5).unwrap();
            assert_eq!(r.outcome.cycles_completed, 5, "{:?}", r.outcome);
            c
        };
        // The stated criterion, read off the fits: the first cycle whose fit (before it) has
        // `confident_cycles` transitions in its window and a mean squared residual per entry at
        // most `confident_residual`; every cycle before it is the ensemble's.
        let expected = |c: &Adaptive, e: &EnsembleSettings| {
            let fits = &c.record().fits;
            let first = fits.iter().find(|f| {
                let n = f.cycle.min(c.settings.window);
                n >= e.confident_cycles && f.cost <= e.confident_residual * (DIM * n) as f64
            });
            (0..first.map_or(5, |f| f.cycle)).collect::<Vec<_>>()
        };
        let default = small_ensemble();
        let c = run(default.clone());
        let cycles = c.record().ensemble_cycles;
        assert_eq!(cycles, expected(&c, &default));
        // The fit became confident within the five cycles (a one-cycle fit far off is not:
        // the ensemble decides again), and the planner decided the rest on the fitted model.
        assert!(!cycles.is_empty() && cycles.len() < 5, "{:?}", c.record().fits);
        assert_eq!(c.planner().decisions(), 5 - cycles.len() as u64);
        assert!((c.planner().model().params().hip.delay_s - 0.02).abs() < 0.002);
        // Three transitions wanted: at least cycles 0–2 are the ensemble's.
        let three = EnsembleSettings { confident_cycles: 3, ..small_ensemble() };
        let c = run(three.clone());
        let cycles = c.record().ensemble_cycles;
        assert_eq!(cycles, expected(&c, &three));
        assert!(cycles.starts_with(&[0, 1, 2]), "{cycles:?}");
        assert_eq!(c.planner().decisions(), 5 - cycles.len() as u64);
        // A residual of 0 is never reached on a mismatched start: the ensemble decides throughout.
        let never = EnsembleSettings { confident_residual: 0.0, ..small_ensemble() };
        let c = run(never);
        assert_eq!(c.record().ensemble_cycles, vec![0, 1, 2, 3, 4]);
        assert_eq!(c.planner().decisions(), 0);
        assert!(c.record().ensemble_cycles_simulated >= 5 * 3 * 10);
    }

    #[test]
    fn the_propagated_covariance_is_the_linear_maps_and_the_end_noise() {
        // A linear map y = A x + b: central differences are exact, so the covariance is
        // A·diag(σ²)·Aᵀ + diag(σ²) to rounding.
        let a = SMatrix::<f64, DIM, DIM>::from_fn(|i, j| {
            ((3 * i + 5 * j) % 7) as f64 - 3.0 + if i == j { 0.5 } else { 0.0 }
        });
        let b = SMatrix::<f64, DIM, 1>::from_fn(|i, _| 0.1 * i as f64);
        let sigma = [0.002, 0.002, 0.0175, 0.0175, 0.02, 0.02, 0.175, 0.175];
        let start = [0.1, 0.4, -0.2, 0.3, 0.5, -0.1, 2.0, -1.0];
        let linear = |x: &[f64; DIM]| {
            let y = a * SMatrix::<f64, DIM, 1>::from(*x) + b;
            Some(<[f64; DIM]>::from(y))
        };
        let s2 = SMatrix::<f64, DIM, DIM>::from_diagonal(&sigma.map(|s| s * s).into());
        let want = a * s2 * a.transpose() + s2;
        let got = propagated_covariance(&start, &sigma, linear);
        assert!((got - want).abs().max() < 1e-12 * want.abs().max(), "{got} against {want}");
        // The identity map doubles the variance (the start's noise carried, the end's added),
        // and uncorrelated entries stay uncorrelated.
        let got = propagated_covariance(&start, &sigma, |x| Some(*x));
        assert!((got - 2.0 * s2).abs().max() < 1e-15, "{got}");
        // A quadratic map xᵢ²: exact, Var((xᵢ + nᵢ)²) = 4xᵢ²σᵢ² + 2σᵢ⁴ for a Gaussian nᵢ (a
        // linearisation would leave out the 2σᵢ⁴), plus σᵢ².
        let got = propagated_covariance(&start, &sigma, |x| Some(x.map(|v| v * v)));
        for i in 0..DIM {
            let want = 4.0 * (start[i] * sigma[i]).powi(2) + 2.0 * sigma[i].powi(4) + sigma[i].powi(2);
            assert!((got[(i, i)] - want).abs() < 1e-12 * want, "entry {i}: {} against {want}", got[(i, i)]);
        }
        // Where the cycle fails above the start in entry 0, its column is one-sided (exact on
        // the linear map); where it fails on both sides of entry 1, that entry's start noise is
        // carried as nothing.
        let got = propagated_covariance(&start, &sigma, |x| {
            (x[0] <= start[0] && (x[1] - start[1]).abs() < 1e-9).then(|| linear(x).unwrap())
        });
        let mut a1 = a;
        a1.column_mut(1).fill(0.0);
        let want = a1 * s2 * a1.transpose() + s2;
        assert!((got - want).abs().max() < 1e-9 * want.abs().max(), "{got} against {want}");
    }

    #[test]
    fn the_propagated_covariance_of_a_cycle_is_its_sampled_one() {
        // The one-cycle map of the nominal robot from the state at cycle 2's start (flat ground,
        // 2.7 Hz): residuals f(x + n) − (f(x) + n′), n and n′ the default set's noise, sampled.
        let robot = Robot::new(RobotParams::preset(DEFAULT_PRESET).unwrap()).unwrap();
        let terrain = Terrain::flat();
        let mut ep = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        ep.advance(2.7).unwrap();
        ep.advance(2.7).unwrap();
        let x = *ep.state();
        let mut work = DecisionWork::default();
        let mut map = |s: &[f64; DIM]| cycle_end(&robot, &terrain, s, Some(2.7), 2.7, &mut work);
        let sigma = default_noise().sigma();
        let cov = propagated_covariance(&x, &sigma, &mut map);
        let centre = map(&x).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let normals = sigma.map(|s| Normal::new(0.0, s).unwrap());
        let samples = 400;
        let mut sum = [0.0; DIM];
        let mut chi2 = 0.0;
        let inv = cov.try_inverse().unwrap();
        for _ in 0..samples {
            let mut start = x;
            for (v, n) in start.iter_mut().zip(&normals) {
                *v += n.sample(&mut rng);
            }
            let end = map(&start).unwrap();
            let d = SMatrix::<f64, DIM, 1>::from_fn(|i, _| end[i] - (centre[i] + normals[i].sample(&mut rng)));
            for i in 0..DIM {
                sum[i] += d[i] * d[i];
            }
            chi2 += (d.transpose() * inv * d)[(0, 0)];
        }
        // Each entry's sampled variance within a factor of 2.5 of the propagated one (400
        // samples: a variance's sampling error is about 7 %). Measured on this build: 0.93–1.09
        // on seven entries, 2.0 on the hip's rate θ̇1, whose end depends on the start's noise
        // beyond its second order. Leaving out the start's noise or the end's would miss by a
        // factor of about 10 on the positions and the hip's rate.
        for i in 0..DIM {
            let ratio = sum[i] / samples as f64 / cov[(i, i)];
            assert!(
                (0.4..2.5).contains(&ratio),
                "entry {i}: sampled {:.3e}, propagated {:.3e}",
                sum[i] / samples as f64,
                cov[(i, i)]
            );
        }
        // The residuals whitened by it: a χ² per entry near 1 (1.28 on this build).
        let per_entry = chi2 / (samples * DIM) as f64;
        assert!((0.8..1.6).contains(&per_entry), "χ² per entry {per_entry}");
    }

    /// The default set's observation noise (2 mm, 2 cm/s, 1°, 10°/s), seed 1.
    fn default_noise() -> Noise {
        Noise {
            position_m: 0.002,
            velocity_mps: 0.02,
            angle_rad: 1f64.to_radians(),
            rate_radps: 10f64.to_radians(),
            seed: 1,
        }
    }

    /// The adapting controller (five actions, depth 1, `adapt` with 3 iterations) after `cycles`
    /// cycles of the nominal robot on flat ground, observed through `noise`.
    fn noisy_nominal(noise: Option<Noise>, adapt: AdaptSettings, cycles: usize) -> Adaptive {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let terrain = Terrain::flat();
        let hz = vec![1.9, 2.3, 2.7, 3.1, 3.3];
        let mpc = MpcSettings { actions_hz: hz, depth: 1, expand: 1, noise, ..MpcSettings::default() };
        let adapt = AdaptSettings { iterations: 3, ..adapt };
        let mut c = Adaptive::new(mpc, adapt, nominal.clone(), terrain.clone()).unwrap();
        let robot = Robot::new(nominal).unwrap();
        let r =
            super::super::play(&mut c, &robot, &terrain, &Start::default(), &SimOptions::default(), cycles).unwrap();
        assert_eq!(r.outcome.cycles_completed, cycles, "{:?}", r.outcome);
        c
    }

    #[test]
    fn told_the_sensors_noise_a_noisy_fit_becomes_confident_and_untold_never() {
        let told = default_noise().spread();
        let cycles = 6;
        let told = AdaptSettings {
            observation_noise: Some(Box::new(told)),
            restart_above: 10.0,
            ensemble: small_ensemble(),
            ..AdaptSettings::default()
        };
        let c = noisy_nominal(Some(default_noise()), told, cycles);
        let record = c.record();
        // Confident within two cycles, by the stated criterion read off the fits: the first fit
        // whose χ² per entry is at most `confident_noise`.
        let bound = record.settings.ensemble.confident_noise;
        let first = record.fits.iter().find(|f| f.cost <= bound * (DIM * f.cycle.min(4)) as f64).map(|f| f.cycle);
        assert_eq!(record.ensemble_cycles, (0..first.unwrap_or(cycles)).collect::<Vec<_>>(), "{:?}", record.fits);
        assert!(record.ensemble_cycles.len() <= 2, "{:?}", record.fits);
        assert_eq!(c.planner().decisions(), (cycles - record.ensemble_cycles.len()) as u64);
        // On the robot it models, the noise alone explains the whitened residuals: every fit's
        // χ² per entry within the bound, and the estimate near the nominal robot.
        for f in &record.fits {
            let per_entry = f.cost / (DIM * f.cycle.min(4)) as f64;
            assert!(per_entry < bound, "{:?}", record.fits);
        }
        // Untold, the same noisy cycles are never confident: the ensemble decides every cycle.
        let untold = AdaptSettings { ensemble: small_ensemble(), ..AdaptSettings::default() };
        let untold = noisy_nominal(Some(default_noise()), untold, cycles);
        assert_eq!(untold.record().ensemble_cycles, (0..cycles).collect::<Vec<_>>(), "{:?}", untold.record().fits);
        assert_eq!(untold.planner().decisions(), 0);
    }

    #[test]
    fn the_ensembles_cycles_are_capped_exactly() {
        // Never confident (a residual of 0 under noise), capped at 2: cycles 0 and 1 are the
        // ensemble's and the planner decides the other four on the estimate.
        let never = |max_cycles| AdaptSettings {
            ensemble: EnsembleSettings { confident_residual: 0.0, max_cycles, ..small_ensemble() },
            ..AdaptSettings::default()
        };
        let c = noisy_nominal(Some(default_noise()), never(Some(2)), 6);
        assert_eq!(c.record().ensemble_cycles, vec![0, 1]);
        assert_eq!(c.planner().decisions(), 4);
        let c = noisy_nominal(Some(default_noise()), never(Some(1)), 3);
        assert_eq!(c.record().ensemble_cycles, vec![0]);
        assert_eq!(c.planner().decisions(), 2);
        // A cap above the cycles played changes nothing: every cycle is the ensemble's.
        let c = noisy_nominal(Some(default_noise()), never(Some(9)), 3);
        assert_eq!(c.record().ensemble_cycles, vec![0, 1, 2]);
    }

    #[test]
    fn the_new_settings_left_at_their_defaults_are_left_out_of_documents() {
        // So a document written with the defaults has the bytes it had before they existed.
        let json = serde_json::to_string(&AdaptSettings::default()).unwrap();
        for key in ["observation_noise", "confident_noise", "max_cycles"] {
            assert!(!json.contains(key), "{key} in {json}");
        }
        let told = crate::error::parse_toml::<AdaptSettings>(
            "adapt",
            "[observation_noise]\nposition_m = 0.002\nvelocity_mps = 0.02\nangle_rad = 0.0175\nrate_radps = 0.175\n\
             [ensemble]\nmax_cycles = 4\nconfident_noise = 2.0\n",
        )
        .unwrap();
        let json = serde_json::to_string(&told).unwrap();
        for key in ["\"observation_noise\":{\"position_m\":0.002", "\"confident_noise\":2.0", "\"max_cycles\":4"] {
            assert!(json.contains(key), "{key} not in {json}");
        }
        assert_eq!(serde_json::from_str::<AdaptSettings>(&json).unwrap(), told);
    }

    #[test]
    fn bad_settings_are_named() {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap();
        let bad_e = |e: EnsembleSettings| e.validate(&nominal).unwrap_err().to_string();
        let bad = |s: AdaptSettings| s.validate().unwrap_err().to_string();
        assert!(bad_e(EnsembleSettings { members: 65, ..EnsembleSettings::default() })
            .contains("adapt.ensemble.members = 65"));
        assert!(bad_e(EnsembleSettings { confident_cycles: 0, ..EnsembleSettings::default() })
            .contains("adapt.ensemble.confident_cycles = 0"));
        assert!(bad_e(EnsembleSettings { rollout_cycles: 51, ..EnsembleSettings::default() })
            .contains("adapt.ensemble.rollout_cycles = 51"));
        let nan = EnsembleSettings { confident_residual: f64::NAN, ..EnsembleSettings::default() };
        assert!(bad_e(nan).contains("adapt.ensemble.confident_residual = NaN"));
        let zero = EnsembleSettings { confident_noise: 0.0, ..EnsembleSettings::default() };
        assert!(bad_e(zero).contains("adapt.ensemble.confident_noise = 0"));
        let none = EnsembleSettings { max_cycles: Some(0), ..EnsembleSettings::default() };
        assert!(bad_e(none).contains("adapt.ensemble.max_cycles = 0"));
        let told = |angle_rad: f64| SensorNoise { position_m: 0.002, velocity_mps: 0.02, angle_rad, rate_radps: 0.17 };
        let noisy = |angle_rad| AdaptSettings {
            observation_noise: Some(Box::new(told(angle_rad))),
            ..AdaptSettings::default()
        };
        assert!(bad(noisy(-0.01)).contains("adapt.observation_noise.angle_rad = -0.01"));
        assert!(bad(noisy(0.0)).contains("adapt.observation_noise.angle_rad = 0"));
        assert!(bad(noisy(f64::NAN)).contains("adapt.observation_noise.angle_rad = NaN"));
        assert!(noisy(0.0175).validate().is_ok());
        // A variant's `[noise]` has a seed; the controller is told the spread only.
        let text = "[observation_noise]\nposition_m = 0.002\nvelocity_mps = 0.02\nangle_rad = 0.0175\nrate_radps = 0.175\nseed = 1\n";
        let e = crate::error::parse_toml::<AdaptSettings>("adapt", text).unwrap_err();
        assert!(e.to_string().contains("seed"), "{e}");
        let text = "[ensemble]\nmembers = 3\n[[ensemble.parameter]]\nkeys = [\"hip.colour\"]\nscale = { uniform = [0.5, 1.0] }\n";
        let e: AdaptSettings = crate::error::parse_toml("adapt", text).unwrap();
        assert_eq!(e.ensemble.members, 3);
        assert!(bad_e(e.ensemble).contains("hip.colour"));
        assert!(bad(AdaptSettings { window: 0, ..AdaptSettings::default() }).contains("adapt.window = 0"));
        assert!(bad(AdaptSettings { min_cycles: 9, ..AdaptSettings::default() }).contains("adapt.min_cycles = 9"));
        assert!(bad(AdaptSettings { parameters: vec![], ..AdaptSettings::default() }).contains("adapt.parameters"));
        let twice = vec![AdaptParam::MassScale, AdaptParam::MassScale];
        assert!(bad(AdaptSettings { parameters: twice, ..AdaptSettings::default() }).contains("mass_scale"));
        let nan = AdaptSettings { prior_weight: f64::NAN, ..AdaptSettings::default() };
        assert!(bad(nan).contains("adapt.prior_weight = NaN"));
        let inf = AdaptSettings { restarts: vec![1.0, f64::INFINITY], ..AdaptSettings::default() };
        assert!(bad(inf).contains("adapt.restarts = inf"));
        let many = AdaptSettings { restarts: vec![1.0; 17], ..AdaptSettings::default() };
        assert!(bad(many).contains("adapt.restarts = 17"));
        let below = AdaptSettings { restart_above: -1.0, ..AdaptSettings::default() };
        assert!(bad(below).contains("adapt.restart_above = -1"));
        let e = crate::error::parse_toml::<AdaptSettings>("adapt", "parameters = [\"colour\"]").unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
    }
}
