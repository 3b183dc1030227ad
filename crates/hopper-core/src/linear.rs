//! Bin-free feedback policies: the hip frequency of each motor cycle as a squashed linear
//! function of the [`crate::observe`] observation at the cycle's start,
//!
//! ω = `center_hz` + `half_range_hz` · tanh(Σ_j w_j · (o_j / s_j) + b)  (Hz),
//!
//! with `o` the observation, `s` fixed typical magnitudes (one per entry) and `w`, `b` the
//! learnt weights. `scripts/train_linear_cmaes.py` trains one with CMA-ES and writes a
//! `hopper.linear/3` document ([`LinearDoc`]) that holds the policy in full, so
//! `hopper simulate --policy lin.json` replays it on any terrain and start ([`crate::policy::Linear`]). The sum runs in
//! entry order and the bias is added last, so another implementation that does the same
//! floating-point operations in the same order gets the same frequencies bit for bit.

use serde::{Deserialize, Serialize};

use crate::error::{check, CoreError};
use crate::observe::Observation;
use crate::params::RobotParams;
use crate::score::EpisodeScore;
use crate::sim::Start;
use crate::terrain::Terrain;

/// Schema tag of a linear-policy document (revision 1: the terrain's edges under `step`; 2: the
/// cycles under `max_steps` and the replay's `steps`; both still read).
pub const LINEAR_SCHEMA: &str = "hopper.linear/3";

/// A linear policy over the observation, squashed into a frequency band.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearPolicy {
    /// The observation's look-ahead distances, m (see [`Observation::new`]).
    pub ahead_m: Vec<f64>,
    /// Typical magnitude of each observation entry, in its unit (m, m/s, rad, rad/s): the
    /// entry is divided by it. One per entry, each finite and positive.
    pub scale: Vec<f64>,
    /// Weight of each scaled entry (dimensionless), one per entry.
    pub weights: Vec<f64>,
    /// Bias b (dimensionless).
    pub bias: f64,
    /// Centre of the frequency band, Hz.
    pub center_hz: f64,
    /// Half-width of the band, Hz: ω stays within `center_hz ± half_range_hz`.
    pub half_range_hz: f64,
}

impl LinearPolicy {
    /// Checks the policy and builds the observation it reads. Errors name the field
    /// (`policy.scale[3]`).
    pub fn observation(&self) -> Result<Observation, CoreError> {
        let obs = Observation::new(self.ahead_m.clone())
            .map_err(|e| CoreError::invalid("policy.ahead_m", format!("{:?}", self.ahead_m), &e.to_string()))?;
        let n = obs.len();
        for (field, len) in [("policy.scale", self.scale.len()), ("policy.weights", self.weights.len())] {
            if len != n {
                return Err(CoreError::invalid(
                    field,
                    format!("{len} entries"),
                    &format!("needs one per observation entry: {n} (7 state entries + {} ahead)", self.ahead_m.len()),
                ));
            }
        }
        for (j, &s) in self.scale.iter().enumerate() {
            check(&format!("policy.scale[{j}]"), s, s.is_finite() && s > 0.0, "must be finite and positive")?;
        }
        for (j, &w) in self.weights.iter().enumerate() {
            check(&format!("policy.weights[{j}]"), w, w.is_finite(), "must be finite")?;
        }
        check("policy.bias", self.bias, self.bias.is_finite(), "must be finite")?;
        check("policy.half_range_hz", self.half_range_hz, self.half_range_hz >= 0.0, "must be ≥ 0")?;
        let (lo, hi) = (self.center_hz - self.half_range_hz, self.center_hz + self.half_range_hz);
        check(
            "policy.center_hz",
            self.center_hz,
            lo > 0.0 && hi <= 100.0,
            "center_hz ± half_range_hz must lie in (0, 100] Hz",
        )?;
        Ok(obs)
    }

    /// The frequency for observation vector `obs` (as [`Observation::observe`] writes it), Hz.
    pub fn omega(&self, obs: &[f64]) -> f64 {
        let z = obs.iter().zip(&self.scale).zip(&self.weights).fold(0.0, |z, ((o, s), w)| z + w * (o / s));
        self.center_hz + self.half_range_hz * (z + self.bias).tanh()
    }
}

/// How a linear policy was trained, as its trainer records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearTraining {
    /// The optimiser, in words (`CMA-ES (cmaes package)`).
    pub optimiser: String,
    /// Simulated episodes spent on training: the training cost.
    pub episodes: u64,
    /// The trainer's settings (its flags), for the record.
    pub settings: serde_json::Map<String, serde_json::Value>,
}

/// A `hopper.linear/3` document: a linear policy, where it was recorded, and its replay there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearDoc {
    /// Always [`LINEAR_SCHEMA`].
    pub schema: String,
    /// The hopper version that wrote it.
    pub version: String,
    /// The robot.
    pub robot: RobotParams,
    /// The terrain of the recorded replay.
    pub terrain: Terrain,
    /// The start of the recorded replay.
    pub start: Start,
    /// Motor cycles per episode (the benchmark: 50; `max_steps` before `hopper.linear/3`, still
    /// read).
    #[serde(alias = "max_steps")]
    pub max_cycles: usize,
    /// The policy.
    pub policy: LinearPolicy,
    /// Its training.
    pub training: LinearTraining,
    /// The policy played on `terrain` from `start`: what `hopper simulate --policy` reproduces.
    pub replay: EpisodeScore,
}

impl LinearDoc {
    /// Parses and checks a linear-policy document (schema, policy, `max_cycles` in 1..=100000).
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        let doc: LinearDoc = serde_json::from_str(text).map_err(|e| CoreError::parse("linear policy", e))?;
        if crate::report::current_schema(&doc.schema) != LINEAR_SCHEMA {
            return Err(CoreError::invalid("schema", &doc.schema, &format!("expected {LINEAR_SCHEMA}")));
        }
        doc.policy.observation()?;
        if doc.max_cycles == 0 || doc.max_cycles > 100_000 {
            return Err(CoreError::invalid("max_cycles", doc.max_cycles, "must be in 1..=100000"));
        }
        let lowest = doc.policy.center_hz - doc.policy.half_range_hz;
        crate::limits::check_episode_time(
            "linear policy",
            doc.max_cycles as f64 / lowest,
            &format!("max_cycles = {} at its lowest frequency, {} Hz", doc.max_cycles, crate::error::num(lowest)),
        )?;
        doc.terrain.validate()?;
        Ok(doc)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy(weights: Vec<f64>, bias: f64) -> LinearPolicy {
        LinearPolicy {
            ahead_m: vec![0.3],
            scale: vec![0.05, 0.5, 1.0, 1.0, 1.0, 50.0, 50.0, 0.05],
            weights,
            bias,
            center_hz: 2.7,
            half_range_hz: 0.8,
        }
    }

    #[test]
    fn the_frequency_is_the_squashed_scaled_sum() {
        let p = policy(vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0], 0.25);
        p.observation().unwrap();
        // Clearance 0.025 m / 0.05 = 0.5; ahead −0.01 m / 0.05 = −0.2, × −2 = 0.4; + 0.25.
        let obs = [0.025, 0.3, 0.0, 0.1, 2.0, 10.0, -10.0, -0.01];
        let want = 2.7 + 0.8 * (0.5f64 + 0.4 + 0.25).tanh();
        assert!((p.omega(&obs) - want).abs() < 1e-15, "{}", p.omega(&obs));
        // Saturates inside the band.
        let big = policy(vec![1e6; 8], 0.0);
        assert!((big.omega(&obs) - 3.5).abs() < 1e-12);
    }

    #[test]
    fn bad_policies_are_named() {
        let cases = [
            (LinearPolicy { weights: vec![0.0; 7], ..policy(vec![], 0.0) }, "policy.weights = 7 entries"),
            (LinearPolicy { scale: vec![0.0; 8], ..policy(vec![0.0; 8], 0.0) }, "policy.scale[0] = 0"),
            (policy(vec![f64::NAN; 8], 0.0), "policy.weights[0] = NaN"),
            (policy(vec![0.0; 8], f64::INFINITY), "policy.bias = inf"),
            (LinearPolicy { half_range_hz: 3.0, ..policy(vec![0.0; 8], 0.0) }, "policy.center_hz = 2.7"),
            (LinearPolicy { ahead_m: vec![9.0], ..policy(vec![0.0; 8], 0.0) }, "policy.ahead_m = [9.0]"),
        ];
        for (p, needle) in cases {
            let msg = p.observation().unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
        }
    }
}
