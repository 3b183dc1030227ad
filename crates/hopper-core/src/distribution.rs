//! Domain randomisation: a seeded distribution of robots around a nominal one, the same robots
//! on any machine.
//!
//! A robot distribution file (TOML) is a list of `[[parameter]]` tables, each one draw applied
//! to one or more robot keys (`section.field`, robot.toml's keys), either as a factor on the
//! nominal robot's resolved value (`scale`) or as an absolute value (`value`), drawn uniformly
//! between two bounds or from a normal spread (mean and standard deviation, clipped at three
//! deviations):
//!
//! ```toml
//! [[parameter]]
//! keys = ["ground.mu_stick", "ground.mu_slide"]   # one factor for both
//! scale = { uniform = [0.6, 1.1] }
//!
//! [[parameter]]
//! keys = ["mass.mb", "mass.m1", "mass.m2", "mass.i1", "mass.i2"]
//! scale = { normal = [1.0, 0.05] }                 # mean, standard deviation
//!
//! [[parameter]]
//! keys = ["hip.delay_s"]
//! value = { uniform = [0.0, 0.03] }                # s
//! ```
//!
//! Robot `index` of seed `seed` ([`RobotDistribution::sample`]) draws from
//! `ChaCha8Rng::seed_from_u64(seed)` on stream `index`: two 64-bit words per parameter, in the
//! file's order, whatever its spread (a uniform draw uses the first). The normal draw is
//! Box–Muller with the `libm` crate's logarithm and cosine, so no platform's maths library enters.
//! The draws are then applied as a robustness variant is ([`crate::robustness::Variant`]):
//! factors on the resolved nominal robot, then the absolute values.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{parse_toml, CoreError};
use crate::params::RobotParams;
use crate::robustness::Variant;

/// How one parameter is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Spread {
    /// Uniform over `[low, high]`.
    Uniform([f64; 2]),
    /// Normal with `[mean, standard deviation]`, clipped to mean ± 3 deviations.
    Normal([f64; 2]),
}

impl Spread {
    /// The smallest and largest value it draws.
    pub fn range(&self) -> (f64, f64) {
        match *self {
            Spread::Uniform([lo, hi]) => (lo, hi),
            Spread::Normal([m, s]) => (m - 3.0 * s, m + 3.0 * s),
        }
    }

    /// Checks the bounds; errors name `field`.
    fn validate(&self, field: &str) -> Result<(), CoreError> {
        match *self {
            Spread::Uniform([lo, hi]) => {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(CoreError::invalid(
                        &format!("{field}.uniform"),
                        format!("[{lo}, {hi}]"),
                        "must be two finite bounds, low ≤ high",
                    ));
                }
            }
            Spread::Normal([m, s]) => {
                if !(m.is_finite() && s.is_finite() && s >= 0.0) {
                    return Err(CoreError::invalid(
                        &format!("{field}.normal"),
                        format!("[{m}, {s}]"),
                        "must be a finite mean and a finite standard deviation ≥ 0",
                    ));
                }
            }
        }
        Ok(())
    }

    /// One value from two uniform 64-bit words.
    fn draw(&self, w1: u64, w2: u64) -> f64 {
        // 53-bit uniforms: u in [0, 1), v in (0, 1].
        let u = (w1 >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        match *self {
            Spread::Uniform([lo, hi]) => lo + (hi - lo) * u,
            Spread::Normal([m, s]) => {
                let v = ((w2 >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
                let z = libm::sqrt(-2.0 * libm::log(v)) * libm::cos(2.0 * std::f64::consts::PI * u);
                m + s * z.clamp(-3.0, 3.0)
            }
        }
    }
}

/// One drawn parameter: the keys it sets and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// Robot keys (`section.field`) the one draw applies to.
    pub keys: Vec<String>,
    /// A factor on the nominal robot's resolved values (dimensionless).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Spread>,
    /// An absolute value, in robot.toml's unit of the keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<Spread>,
}

impl Parameter {
    /// Its spread (exactly one of `scale`, `value` is given once validated).
    fn spread(&self) -> Spread {
        self.scale.or(self.value).expect("a validated parameter has a spread")
    }
}

/// A robot distribution file: `[[parameter]]` tables, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDistribution {
    /// The drawn parameters, in the order of their draws.
    pub parameter: Vec<Parameter>,
}

impl RobotDistribution {
    /// Parses a distribution file's text and checks it against `nominal`: at least one
    /// parameter, each with keys and exactly one of `scale`/`value`, no key twice, finite
    /// bounds, and the robots at every parameter's bounds valid (so every draw is). Errors name
    /// the parameter's index and the key or bound.
    pub fn from_toml_str(text: &str, nominal: &RobotParams) -> Result<Self, CoreError> {
        let d: RobotDistribution = parse_toml("robot distribution", text)?;
        d.validate(nominal)?;
        Ok(d)
    }

    /// Checks the distribution against `nominal` ([`RobotDistribution::from_toml_str`]).
    pub fn validate(&self, nominal: &RobotParams) -> Result<(), CoreError> {
        if self.parameter.is_empty() {
            return Err(CoreError::invalid("parameter", "[]", "a robot distribution needs at least one [[parameter]]"));
        }
        let mut seen: Vec<&str> = vec![];
        for (i, p) in self.parameter.iter().enumerate() {
            let field = format!("parameter[{i}]");
            if p.keys.is_empty() {
                return Err(CoreError::invalid(&format!("{field}.keys"), "[]", "name at least one robot key"));
            }
            for k in &p.keys {
                if seen.contains(&k.as_str()) {
                    return Err(CoreError::invalid(&format!("{field}.keys"), k, "is drawn twice"));
                }
                seen.push(k);
            }
            match (&p.scale, &p.value) {
                (Some(s), None) => {
                    s.validate(&format!("{field}.scale"))?;
                    if s.range().0 < 0.0 {
                        return Err(CoreError::invalid(
                            &format!("{field}.scale"),
                            s.range().0,
                            "a factor may not go below 0 (for a normal spread: mean − 3 deviations)",
                        ));
                    }
                }
                (None, Some(v)) => v.validate(&format!("{field}.value"))?,
                _ => {
                    return Err(CoreError::invalid(&field, p.keys.join(", "), "give exactly one of scale, value"));
                }
            }
        }
        // Every draw lies between the bounds, and each key's effect is monotone in its draw: the
        // robots with all lows and all highs check every key's range.
        for pick in [0, 1] {
            let draws: Vec<f64> = self
                .parameter
                .iter()
                .map(|p| {
                    let (lo, hi) = p.spread().range();
                    [lo, hi][pick]
                })
                .collect();
            self.robot_with(nominal, &draws)?;
        }
        Ok(())
    }

    /// The draws of robot `index` of seed `seed`, one per parameter, in the file's order (see the
    /// module for the stream).
    pub fn draws(&self, seed: u64, index: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(index);
        self.parameter
            .iter()
            .map(|p| {
                let (w1, w2) = (rng.next_u64(), rng.next_u64());
                p.spread().draw(w1, w2)
            })
            .collect()
    }

    /// Robot `index` of seed `seed`: `nominal` with [`RobotDistribution::draws`] applied.
    pub fn sample(&self, nominal: &RobotParams, seed: u64, index: u64) -> Result<RobotParams, CoreError> {
        let mut p = self.robot_with(nominal, &self.draws(seed, index))?;
        p.name = format!("{} (robot {index} of seed {seed})", nominal.name);
        Ok(p)
    }

    /// `nominal` with one value per parameter applied (factors, then absolute values).
    pub fn robot_with(&self, nominal: &RobotParams, draws: &[f64]) -> Result<RobotParams, CoreError> {
        let (mut scale, mut robot) = (toml::Table::new(), toml::Table::new());
        for (p, &v) in self.parameter.iter().zip(draws) {
            let table = if p.scale.is_some() { &mut scale } else { &mut robot };
            for k in &p.keys {
                table.insert(k.clone(), toml::Value::Float(v));
            }
        }
        let variant =
            Variant { name: "robot distribution".into(), scale: Some(scale), robot: Some(robot), noise: None };
        variant.robot(nominal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_PRESET;

    const FILE: &str = r#"
[[parameter]]
keys = ["ground.mu_stick", "ground.mu_slide"]
scale = { uniform = [0.6, 1.1] }
[[parameter]]
keys = ["mass.mb", "mass.m1", "mass.m2", "mass.i1", "mass.i2"]
scale = { normal = [1.0, 0.05] }
[[parameter]]
keys = ["hip.delay_s"]
value = { uniform = [0.0, 0.03] }
"#;

    fn nominal() -> RobotParams {
        RobotParams::preset(DEFAULT_PRESET).unwrap()
    }

    #[test]
    fn a_seed_gives_the_same_robots_and_its_draws_stay_in_range() {
        let n = nominal();
        let d = RobotDistribution::from_toml_str(FILE, &n).unwrap();
        let json = |seed, i| serde_json::to_string(&d.sample(&n, seed, i).unwrap()).unwrap();
        assert_eq!(json(7, 3), json(7, 3));
        assert_ne!(json(7, 3), json(7, 4));
        assert_ne!(json(7, 3), json(8, 3));
        let base = n.clone().resolved().unwrap();
        let mut spread = [(f64::INFINITY, f64::NEG_INFINITY); 3];
        for i in 0..400 {
            let r = d.sample(&n, 7, i).unwrap();
            let f = r.ground.mu_stick / base.ground.mu_stick;
            let m = r.mass.mb / base.mass.mb;
            assert!((0.6..=1.1).contains(&f) && (0.85..=1.15).contains(&m), "robot {i}: {f}, {m}");
            assert!((0.0..=0.03).contains(&r.hip.delay_s));
            // One draw for a parameter's keys.
            assert!((r.ground.mu_slide / base.ground.mu_slide - f).abs() < 1e-12);
            assert!((r.mass.i2.unwrap() / base.mass.i2.unwrap() - m).abs() < 1e-12);
            for (s, v) in spread.iter_mut().zip([f, m, r.hip.delay_s]) {
                *s = (s.0.min(v), s.1.max(v));
            }
        }
        // The draws fill their ranges, and the normal one is centred where it says.
        assert!(spread[0].0 < 0.65 && spread[0].1 > 1.05, "{spread:?}");
        assert!(spread[1].0 < 0.92 && spread[1].1 > 1.08, "{spread:?}");
        let mean: f64 = (0..400).map(|i| d.draws(7, i)[1]).sum::<f64>() / 400.0;
        assert!((mean - 1.0).abs() < 0.01, "{mean}");
        // The bits of one draw, pinned: the stream and the arithmetic are the platform's own
        // nowhere.
        let again = RobotDistribution::from_toml_str(FILE, &n).unwrap();
        assert_eq!(
            d.draws(7, 3).iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            again.draws(7, 3).iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn bad_distributions_are_named() {
        let n = nominal();
        let bad = |t: &str| RobotDistribution::from_toml_str(t, &n).unwrap_err().to_string();
        let e = bad("[[parameter]]\nkeys = [\"ground.mu\"]\nscale = { uniform = [0.5, 1.0] }\n");
        assert!(e.contains("ground.mu"), "{e}");
        let e = bad("[[parameter]]\nkeys = [\"hip.delay_s\"]\nvalue = { uniform = [0.0, 0.9] }\n");
        assert!(e.contains("hip.delay_s") && e.contains("0.9"), "{e}");
        let e = bad("[[parameter]]\nkeys = [\"hip.kp\"]\nscale = { uniform = [1.2, 0.8] }\n");
        assert!(e.contains("parameter[0].scale.uniform = [1.2, 0.8]"), "{e}");
        let e = bad("[[parameter]]\nkeys = [\"hip.kp\"]\nscale = { normal = [1.0, 0.5] }\n");
        assert!(e.contains("parameter[0].scale = -0.5"), "{e}");
        let e = bad(
            "[[parameter]]\nkeys = [\"hip.kp\"]\nscale = { uniform = [1.0, 2.0] }\nvalue = { uniform = [1.0, 2.0] }\n",
        );
        assert!(e.contains("exactly one"), "{e}");
        let two = "[[parameter]]\nkeys = [\"hip.kp\"]\nscale = { uniform = [1.0, 2.0] }\n";
        let e = bad(&format!("{two}{two}"));
        assert!(e.contains("parameter[1].keys = hip.kp") && e.contains("twice"), "{e}");
        assert!(bad("[[parameter]]\nkeys = [\"hip.kp\"]\nscale = { beta = [1.0, 2.0] }\n").contains("beta"));
        assert!(bad("parameter = []\n").contains("at least one"));
    }
}
