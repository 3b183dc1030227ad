//! Robustness to the robot a policy meets (`hopper study robustness`, docs/robustness.md): robot
//! variants as data, each a change of the nominal robot and an optional noise on the state the
//! policies observe.
//!
//! A variants file (TOML) is a list of `[[variant]]` tables:
//!
//! ```toml
//! [[variant]]
//! name = "friction -30 %"
//! [variant.scale]          # factors on the nominal robot's resolved values
//! ground.mu_stick = 0.7
//! ground.mu_slide = 0.7
//! [variant.robot]          # absolute values, robot.toml's keys
//! hip.delay_s = 0.02
//! [variant.noise]          # observation noise, as the controller's `Noise`
//! position_m = 0.002
//! velocity_mps = 0.02
//! angle_rad = 0.0175
//! rate_radps = 0.175
//! seed = 1
//! ```
//!
//! Scales apply to the nominal robot after it is resolved, so the inertias that default to
//! uniform rods (`mass.i1`, `mass.i2`) can be scaled with the masses; the overlay then sets
//! absolute values. A key may not be both scaled and set. [`DEFAULT_VARIANTS`] is the default
//! set.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{check, parse_toml, CoreError};
use crate::params::RobotParams;
use crate::policy::Noise;

/// The default variants file: the nominal robot, masses ±10 % (inertias too), knee spring
/// −20 %, friction −30 %, hip gains −30 %, a 20 ms hip delay, observation noise (2 mm, 2 cm/s,
/// 1°, 10°/s), and that noise with masses +10 %.
pub const DEFAULT_VARIANTS: &str = include_str!("../variants/default.toml");

/// One robot variant: a change of the nominal robot and an optional observation noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Its name, the row label of the study's tables.
    pub name: String,
    /// Factors on the nominal robot's resolved values, by `section.field` (dimensionless).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub scale: toml::Table,
    /// Absolute values, by `section.field`, in robot.toml's units.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub robot: toml::Table,
    /// Noise on the state the policies that read it observe (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<Noise>,
}

/// A variants file: `[[variant]]` tables, in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variants {
    /// The variants, in the file's order.
    pub variant: Vec<Variant>,
}

impl Variants {
    /// Parses a variants file's text; checks that there is at least one variant, that names
    /// are unique and that every noise is in range (each variant's robot is checked when it is
    /// resolved against the nominal one, [`Variant::robot`]).
    pub fn from_toml_str(text: &str) -> Result<Self, CoreError> {
        let v: Variants = parse_toml("variants", text)?;
        if v.variant.is_empty() {
            return Err(CoreError::invalid("variant", "[]", "a variants file needs at least one [[variant]]"));
        }
        for (i, a) in v.variant.iter().enumerate() {
            if v.variant[..i].iter().any(|b| b.name == a.name) {
                return Err(CoreError::invalid("variant.name", format!("{:?}", a.name), "is given twice"));
            }
            if let Some(n) = &a.noise {
                check_noise(&a.name, n)?;
            }
        }
        Ok(v)
    }

    /// The default set, [`DEFAULT_VARIANTS`].
    pub fn default_set() -> Self {
        Variants::from_toml_str(DEFAULT_VARIANTS).expect("the embedded variants file parses")
    }

    /// Every variant's robot over `nominal` ([`Variant::robot`]), in order.
    pub fn robots(&self, nominal: &RobotParams) -> Result<Vec<RobotParams>, CoreError> {
        self.variant.iter().map(|v| v.robot(nominal)).collect()
    }
}

/// Checks a variant's noise; errors name the variant and the field.
fn check_noise(name: &str, n: &Noise) -> Result<(), CoreError> {
    for (field, v) in [
        ("position_m", n.position_m),
        ("velocity_mps", n.velocity_mps),
        ("angle_rad", n.angle_rad),
        ("rate_radps", n.rate_radps),
    ] {
        check(&format!("variant {name:?}: noise.{field}"), v, (0.0..=1.0).contains(&v), "must be in [0, 1]")?;
    }
    Ok(())
}

/// A table of `section.field = value` keys (TOML's dotted keys are nested tables) as its
/// flat keys, in order.
fn flatten(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, toml::Value>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            other => {
                out.insert(key, other.clone());
            }
        }
    }
}

impl Variant {
    /// This variant's robot: `nominal` resolved, its scaled values multiplied by their factors,
    /// then its overlay's values set; validated and resolved. Errors name the variant and the
    /// key (`variant "x": scale.ground.mu = 0.7: is not a robot parameter`).
    pub fn robot(&self, nominal: &RobotParams) -> Result<RobotParams, CoreError> {
        let named = |e: CoreError| CoreError::parse(&format!("variant {:?}", self.name), e);
        let base = nominal.clone().resolved().map_err(named)?;
        let doc = serde_json::to_value(&base).expect("parameters are plain values");
        let (mut scales, mut sets) = (BTreeMap::new(), BTreeMap::new());
        flatten("", &self.scale, &mut scales);
        flatten("", &self.robot, &mut sets);
        let mut overrides: Vec<(String, serde_json::Value)> = vec![];
        for (key, factor) in &scales {
            let bad = |why: &str| named(CoreError::invalid(&format!("scale.{key}"), factor, why));
            let f = factor.as_float().or_else(|| factor.as_integer().map(|i| i as f64));
            let f = f.filter(|f| f.is_finite() && *f >= 0.0).ok_or_else(|| bad("must be a finite factor ≥ 0"))?;
            if sets.contains_key(key) {
                return Err(bad("is also set in [variant.robot]; give one of the two"));
            }
            let value = key
                .split_once('.')
                .and_then(|(s, k)| doc.get(s).and_then(|s| s.get(k)))
                .and_then(|v| v.as_f64())
                .ok_or_else(|| bad("is not a numeric robot parameter (section.field)"))?;
            overrides.push((key.clone(), serde_json::json!(value * f)));
        }
        for (key, value) in sets {
            let v = serde_json::to_value(&value).map_err(|e| named(CoreError::parse(&key, e)))?;
            overrides.push((key, v));
        }
        base.with_overrides(&overrides).map_err(named)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_PRESET;

    /// Every parameter of `p` by its `section.field` key.
    fn fields(p: &RobotParams) -> BTreeMap<String, serde_json::Value> {
        let doc = serde_json::to_value(p).unwrap();
        let mut out = BTreeMap::new();
        for (s, v) in doc.as_object().unwrap() {
            match v.as_object() {
                Some(o) => out.extend(o.iter().map(|(k, x)| (format!("{s}.{k}"), x.clone()))),
                None => {
                    out.insert(s.clone(), v.clone());
                }
            }
        }
        out.entry("hip.delay_s".into()).or_insert(serde_json::json!(p.hip.delay_s));
        out
    }

    #[test]
    fn a_variant_changes_exactly_the_parameters_it_names() {
        let nominal = RobotParams::preset(DEFAULT_PRESET).unwrap().resolved().unwrap();
        let before = fields(&nominal);
        let set = Variants::default_set();
        assert_eq!(set.variant.len(), 9);
        for v in &set.variant {
            let after = fields(&v.robot(&nominal).unwrap());
            let (mut named, mut flat) = (BTreeMap::new(), BTreeMap::new());
            flatten("", &v.scale, &mut named);
            flatten("", &v.robot, &mut flat);
            let changed: Vec<&String> = before.keys().filter(|k| before[*k] != after[*k]).collect();
            let names: Vec<&String> = named.keys().chain(flat.keys()).collect();
            let mut names = names;
            names.sort();
            assert_eq!(changed, names, "{}", v.name);
            for (k, f) in &named {
                let (b, a) = (before[k].as_f64().unwrap(), after[k].as_f64().unwrap());
                assert_eq!(a, b * f.as_float().unwrap(), "{}: {k}", v.name);
            }
            for (k, x) in &flat {
                assert_eq!(after[k].as_f64(), x.as_float(), "{}: {k}", v.name);
            }
        }
        // The scaled masses scale the inertias too, and the delay is 20 ms.
        let heavy = set.variant[1].robot(&nominal).unwrap();
        assert!((heavy.mass.i1.unwrap() / nominal.mass.i1.unwrap() - 1.1).abs() < 1e-12);
        assert_eq!(set.variant[6].robot(&nominal).unwrap().hip.delay_s, 0.02);
        assert!(set.variant[7].noise.is_some() && set.variant[0].noise.is_none());
    }

    #[test]
    fn bad_variants_are_named() {
        let nominal = RobotParams::default();
        let one = |body: &str| {
            let text = format!("[[variant]]\nname = \"v\"\n{body}");
            Variants::from_toml_str(&text).and_then(|s| s.variant[0].robot(&nominal)).unwrap_err().to_string()
        };
        assert!(one("[variant.scale]\nground.mu = 0.7\n").contains("scale.ground.mu = 0.7"));
        assert!(one("[variant.scale]\nground.mu_stick = -1.0\n").contains("scale.ground.mu_stick = -1"));
        assert!(one("[variant.robot]\nhip.delay_s = 0.9\n").contains("hip.delay_s"));
        assert!(one("[variant.robot]\nhip.kp = 1.0\n[variant.scale]\nhip.kp = 0.5\n").contains("also set"));
        let noise =
            "[variant.noise]\nposition_m = 2.0\nvelocity_mps = 0.0\nangle_rad = 0.0\nrate_radps = 0.0\nseed = 1\n";
        assert!(one(noise).contains("noise.position_m = 2"));
        assert!(one("colour = 1\n").contains("colour"));
        let twice = "[[variant]]\nname = \"a\"\n[[variant]]\nname = \"a\"\n";
        assert!(Variants::from_toml_str(twice).unwrap_err().to_string().contains("given twice"));
        assert!(Variants::from_toml_str("variant = []\n").unwrap_err().to_string().contains("at least one"));
    }
}
