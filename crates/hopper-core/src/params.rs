//! Robot parameters: every value of the paper's Table I and Appendix, and every choice of the
//! reconstruction (docs/MODEL.md §7), each a named field with its default.
//!
//! The struct is what `robot.toml` holds, in its units: lengths in m, masses in kg, angles in
//! degrees (fields ending in `_deg`), frequencies in Hz. [`crate::dynamics::Model`] compiles it
//! into SI values for the simulator. Any subset of keys may be given; the rest keep their
//! defaults. Unknown keys, wrong types and out-of-range values are errors naming the key.

use serde::{Deserialize, Serialize};

use crate::error::{check, parse_toml, CoreError};

/// The preset a run uses when no robot is given, and the base of a robot file that names none.
pub const DEFAULT_PRESET: &str = "calibrated";

/// A preset's `robot.toml` text: the keys where it differs from [`RobotParams::default`].
fn preset_toml(name: &str) -> Result<&'static str, CoreError> {
    match name {
        "paper" => Ok("name = \"paper\"\n"),
        "calibrated" => Ok(include_str!("../presets/calibrated.toml")),
        _ => Err(CoreError::invalid("preset", name, "known presets: paper, calibrated")),
    }
}

/// Which side of the knee angle the spring spans (MODEL.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpringSide {
    /// Across the reflex side of the knee: flexing the knee stretches the spring (σ = −1).
    Outside,
    /// Across the interior angle: extending the knee stretches the spring (σ = +1).
    Inside,
}

/// Which way the knee points (MODEL.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KneeBend {
    /// The knee points toward +x; the lower segment is rotated back (s2 = +1).
    Forward,
    /// The knee points toward −x (s2 = −1).
    Backward,
}

/// Segment lengths and the body bar, m (Table I).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Geometry {
    /// Lower leg segment l0, knee to foot, m (Table I: 150 mm).
    pub l0: f64,
    /// Spring attachment on the upper segment l1, from the knee, m (Table I: 30 mm).
    pub l1: f64,
    /// Spring attachment on the lower segment l2, from the knee, m (Table I: 30 mm).
    pub l2: f64,
    /// Upper leg segment l3, hip to knee, m (Table I: 120 mm).
    pub l3: f64,
    /// Rear end of the body bar relative to the hip, m (reconstruction; −l4 = −0.110).
    pub body_back: f64,
    /// Front end of the body bar relative to the hip, m (reconstruction: 0).
    pub body_front: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        Geometry { l0: 0.150, l1: 0.030, l2: 0.030, l3: 0.120, body_back: -0.110, body_front: 0.0 }
    }
}

/// Masses, centres of mass and inertias (reconstruction; total 0.80 kg from Table I).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Masses {
    /// Body mass mb, kg (reconstruction: 0.58).
    pub mb: f64,
    /// Upper segment mass m1, kg (reconstruction: 0.11).
    pub m1: f64,
    /// Lower segment mass m2, kg (reconstruction: 0.11).
    pub m2: f64,
    /// Upper segment centre of mass c1, from the hip, m (default: l3/2, a uniform rod).
    pub c1: Option<f64>,
    /// Lower segment centre of mass c2, from the knee, m (default: l0/2, a uniform rod).
    pub c2: Option<f64>,
    /// Upper segment inertia I1 about its centre of mass, kg·m² (default: m1·l3²/12).
    pub i1: Option<f64>,
    /// Lower segment inertia I2 about its centre of mass, kg·m² (default: m2·l0²/12).
    pub i2: Option<f64>,
}

impl Default for Masses {
    fn default() -> Self {
        Masses { mb: 0.58, m1: 0.11, m2: 0.11, c1: None, c2: None, i1: None, i2: None }
    }
}

/// The passive knee: spring (eq. 2), stops and failure thresholds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Knee {
    /// Rest angle θ2rest of the knee's interior angle, degrees (Table I: 120).
    pub rest_deg: f64,
    /// Spring constant Ksp, N/m (Appendix: 600).
    pub k: f64,
    /// Spring damping Dsp, N·s/m (Appendix: 10).
    pub d: f64,
    /// Which side of the knee the spring spans (reconstruction: outside).
    pub spring_side: SpringSide,
    /// Whether the spring only pulls and goes slack when shorter than its rest length
    /// (reconstruction: true, the paper's "tension springs").
    pub tension_only: bool,
    /// Which way the knee points (reconstruction: forward).
    pub bends: KneeBend,
    /// Flexion stop: below this interior angle a stop pushes back, degrees (reconstruction: 118).
    pub flex_stop_deg: f64,
    /// Extension stop: above this interior angle a stop pushes back, degrees (reconstruction: 122).
    pub ext_stop_deg: f64,
    /// Stop stiffness, N·m/rad (reconstruction: 200).
    pub k_stop: f64,
    /// Stop damping, N·m·s/rad (reconstruction: 0.3).
    pub c_stop: f64,
    /// Failure below this interior angle (`knee_flex_limit`), degrees (reconstruction: 103).
    pub fail_min_deg: f64,
    /// Failure above this interior angle (`knee_ext_limit`), degrees (reconstruction: 137).
    pub fail_max_deg: f64,
}

impl Default for Knee {
    fn default() -> Self {
        Knee {
            rest_deg: 120.0,
            k: 600.0,
            d: 10.0,
            spring_side: SpringSide::Outside,
            tension_only: true,
            bends: KneeBend::Forward,
            flex_stop_deg: 118.0,
            ext_stop_deg: 122.0,
            k_stop: 200.0,
            c_stop: 0.3,
            fail_min_deg: 103.0,
            fail_max_deg: 137.0,
        }
    }
}

/// The hip servo: PD control of the sinusoid of eq. 5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Hip {
    /// Proportional gain Kp, N·m/rad (Appendix: 15).
    pub kp: f64,
    /// Derivative gain Kd, N·m·s/rad (Appendix: 0.01).
    pub kd: f64,
    /// Oscillation amplitude A, degrees (§II: 35).
    pub amplitude_deg: f64,
    /// Oscillation offset B, degrees (§II: 40).
    pub offset_deg: f64,
    /// Phase φ0 of the sinusoid at the start of every motor cycle, degrees (reconstruction: 180,
    /// the foot first swings backward).
    pub phase_deg: f64,
    /// Largest servo torque, N·m; `None` for no limit (reconstruction: none).
    pub torque_limit: Option<f64>,
    /// Whether increasing θ1 swings the knee toward +x (s1 = +1; reconstruction: true).
    pub forward_positive: bool,
    /// Pure delay of the servo: it tracks the target of eq. 5 as it was `delay_s` earlier,
    /// s (default 0, the paper's ideal servo; `python -m hopper.servo identify` measures it).
    /// Left out of documents while 0, so results without a delay keep their bytes.
    #[serde(skip_serializing_if = "is_zero")]
    pub delay_s: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for Hip {
    fn default() -> Self {
        Hip {
            kp: 15.0,
            kd: 0.01,
            amplitude_deg: 35.0,
            offset_deg: 40.0,
            phase_deg: 180.0,
            torque_limit: None,
            forward_positive: true,
            delay_s: 0.0,
        }
    }
}

/// The ground: the nonlinear spring-damper of eq. 3 and Coulomb friction of eq. 4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ground {
    /// Ground stiffness a, N/m³ (Appendix: 2.5e5, written −2.5e5 in the paper's sign convention).
    pub a: f64,
    /// Ground damping b, s/m (Appendix: 3.3).
    pub b: f64,
    /// Static friction coefficient μ_stick (Appendix: 0.6).
    pub mu_stick: f64,
    /// Sliding friction coefficient μ_slide (Appendix: 0.5).
    pub mu_slide: f64,
    /// Gravitational acceleration g, m/s² (9.81).
    pub gravity: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Ground { a: 2.5e5, b: 3.3, mu_stick: 0.6, mu_slide: 0.5, gravity: 9.81 }
    }
}

/// Integrator tolerances (reconstruction).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Solver {
    /// Relative tolerance (default 1e-6).
    pub rtol: f64,
    /// Absolute tolerance, in m, rad, m/s and rad/s alike (default 1e-9).
    pub atol: f64,
    /// Largest step, s (default 0.01).
    pub max_step: f64,
}

impl Default for Solver {
    fn default() -> Self {
        Solver { rtol: 1e-6, atol: 1e-9, max_step: 0.01 }
    }
}

/// Every parameter of the robot model, grouped as in `robot.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RobotParams {
    /// A name for the robot (free text; presets set it).
    pub name: String,
    /// The preset these values started from (`paper`, `calibrated`; empty for none). A robot
    /// file may name its base here; otherwise it is the preset in use.
    pub preset: String,
    /// Segment lengths and the body bar.
    pub geometry: Geometry,
    /// Masses, centres of mass, inertias.
    pub mass: Masses,
    /// The passive knee.
    pub knee: Knee,
    /// The hip servo.
    pub hip: Hip,
    /// The ground contact.
    pub ground: Ground,
    /// The integrator.
    pub solver: Solver,
}

impl RobotParams {
    /// Parses `robot.toml` text over the preset it names (`preset = "paper"`), or else over
    /// [`DEFAULT_PRESET`]: any subset of keys overrides the preset's values.
    pub fn from_toml_str(text: &str) -> Result<Self, CoreError> {
        RobotParams::from_toml_over(None, text)
    }

    /// Parses `robot.toml` text over preset `base` (`None`: the one the text names, else
    /// [`DEFAULT_PRESET`]); the keys the text gives replace the preset's. A text that names a
    /// different preset than `base` is an error naming both. The result is validated and has
    /// every optional value filled in, so it serialises to a complete record.
    pub fn from_toml_over(base: Option<&str>, text: &str) -> Result<Self, CoreError> {
        // Parsing into the struct first reports unknown keys and wrong types with their line.
        let own: RobotParams = parse_toml("robot", text)?;
        let table: toml::Table = parse_toml("robot", text)?;
        let named = table.contains_key("preset").then_some(own.preset.as_str());
        let preset = match (base, named) {
            (Some(b), Some(n)) if b != n => {
                return Err(CoreError::invalid(
                    "preset",
                    n,
                    &format!("the robot file's preset differs from the preset asked for ({b})"),
                ))
            }
            (Some(b), _) => b,
            (None, Some(n)) => n,
            (None, None) => DEFAULT_PRESET,
        };
        let mut merged: toml::Table = parse_toml("preset", preset_toml(preset)?)?;
        for (key, value) in table {
            match (merged.get_mut(&key), value) {
                (Some(toml::Value::Table(section)), toml::Value::Table(given)) => section.extend(given),
                (_, value) => {
                    merged.insert(key, value);
                }
            }
        }
        merged.insert("preset".into(), toml::Value::String(preset.into()));
        let p: RobotParams = toml::Value::Table(merged).try_into().map_err(|e| CoreError::parse("robot", e))?;
        p.resolved()
    }

    /// A named preset: `paper` (every value the paper states, MODEL.md's reconstruction for the
    /// rest) or `calibrated` (the same stated values, the reconstruction's knee stops chosen by
    /// the calibration search of `docs/fidelity.md`).
    pub fn preset(name: &str) -> Result<Self, CoreError> {
        RobotParams::from_toml_over(Some(name), "")
    }

    /// Overrides single parameters by their field name (`mb`, `flex_stop_deg`, `mu_stick`, …),
    /// unique across the sections, or by `section.field`. The result is validated and resolved.
    pub fn with_overrides(&self, overrides: &[(String, serde_json::Value)]) -> Result<Self, CoreError> {
        let mut doc = serde_json::to_value(self).expect("parameters are plain values");
        // A value left out of documents while zero is a parameter all the same.
        if let Some(hip) = doc.get_mut("hip").and_then(|h| h.as_object_mut()) {
            hip.entry("delay_s").or_insert(serde_json::json!(self.hip.delay_s));
        }
        for (key, value) in overrides {
            let (section, field) = match key.split_once('.') {
                Some((s, f)) => (s.to_string(), f.to_string()),
                None => {
                    let found = doc
                        .as_object()
                        .into_iter()
                        .flatten()
                        .find_map(|(s, v)| v.as_object().filter(|o| o.contains_key(key)).map(|_| s.clone()));
                    let Some(s) = found else {
                        return Err(CoreError::invalid(key, value, "is not a robot parameter"));
                    };
                    (s, key.clone())
                }
            };
            match doc.get_mut(&section).and_then(|s| s.as_object_mut()).filter(|o| o.contains_key(&field)) {
                Some(obj) => {
                    obj.insert(field, value.clone());
                }
                None => return Err(CoreError::invalid(key, value, "is not a robot parameter")),
            }
        }
        let p: RobotParams = serde_json::from_value(doc).map_err(|e| CoreError::parse("robot", e))?;
        p.resolved()
    }

    /// Validates and fills in the values that default to uniform rods.
    pub fn resolved(mut self) -> Result<Self, CoreError> {
        self.validate()?;
        let (g, m) = (&self.geometry, &mut self.mass);
        m.c1.get_or_insert(g.l3 / 2.0);
        m.c2.get_or_insert(g.l0 / 2.0);
        m.i1.get_or_insert(m.m1 * g.l3 * g.l3 / 12.0);
        m.i2.get_or_insert(m.m2 * g.l0 * g.l0 / 12.0);
        Ok(self)
    }

    /// Checks every value; the error names the key (`section.field`) and its value.
    pub fn validate(&self) -> Result<(), CoreError> {
        let g = &self.geometry;
        check("geometry.l0", g.l0, g.l0 > 0.0 && g.l0 <= 10.0, "must be in (0, 10] m")?;
        check("geometry.l1", g.l1, g.l1 > 0.0 && g.l1 <= 10.0, "must be in (0, 10] m")?;
        check("geometry.l2", g.l2, g.l2 > 0.0 && g.l2 <= 10.0, "must be in (0, 10] m")?;
        check("geometry.l3", g.l3, g.l3 > 0.0 && g.l3 <= 10.0, "must be in (0, 10] m")?;
        check(
            "geometry.body_back",
            g.body_back,
            g.body_back <= 0.0 && g.body_back >= -10.0,
            "must be in [−10, 0] m (behind the hip)",
        )?;
        check(
            "geometry.body_front",
            g.body_front,
            g.body_front >= 0.0 && g.body_front <= 10.0,
            "must be in [0, 10] m (ahead of the hip)",
        )?;
        let m = &self.mass;
        check("mass.mb", m.mb, m.mb > 0.0 && m.mb <= 1e3, "must be in (0, 1000] kg")?;
        check("mass.m1", m.m1, m.m1 > 0.0 && m.m1 <= 1e3, "must be in (0, 1000] kg")?;
        check("mass.m2", m.m2, m.m2 > 0.0 && m.m2 <= 1e3, "must be in (0, 1000] kg")?;
        for (key, v) in [("mass.c1", m.c1), ("mass.c2", m.c2)] {
            if let Some(v) = v {
                check(key, v, v > 0.0 && v <= 10.0, "must be in (0, 10] m (a segment needs its mass off the joint)")?;
            }
        }
        for (key, v) in [("mass.i1", m.i1), ("mass.i2", m.i2)] {
            if let Some(v) = v {
                check(key, v, (0.0..=1e5).contains(&v), "must be in [0, 1e5] kg·m²")?;
            }
        }
        let k = &self.knee;
        check("knee.rest_deg", k.rest_deg, k.rest_deg > 0.0 && k.rest_deg < 180.0, "must be in (0, 180) degrees")?;
        check("knee.k", k.k, k.k >= 0.0 && k.k <= 1e9, "must be in [0, 1e9] N/m")?;
        check("knee.d", k.d, k.d >= 0.0 && k.d <= 1e6, "must be in [0, 1e6] N·s/m")?;
        check("knee.k_stop", k.k_stop, k.k_stop >= 0.0 && k.k_stop <= 1e6, "must be in [0, 1e6] N·m/rad")?;
        check("knee.c_stop", k.c_stop, k.c_stop >= 0.0 && k.c_stop <= 1e4, "must be in [0, 1e4] N·m·s/rad")?;
        check(
            "knee.fail_min_deg",
            k.fail_min_deg,
            k.fail_min_deg > 0.0 && k.fail_min_deg < k.fail_max_deg,
            "must be in (0, fail_max_deg)",
        )?;
        check("knee.fail_max_deg", k.fail_max_deg, k.fail_max_deg < 180.0, "must be < 180 degrees")?;
        check(
            "knee.flex_stop_deg",
            k.flex_stop_deg,
            k.flex_stop_deg > k.fail_min_deg && k.flex_stop_deg <= k.ext_stop_deg,
            &format!("must lie in (fail_min_deg = {}, ext_stop_deg = {}]", k.fail_min_deg, k.ext_stop_deg),
        )?;
        check(
            "knee.ext_stop_deg",
            k.ext_stop_deg,
            k.ext_stop_deg < k.fail_max_deg,
            &format!("must be below fail_max_deg = {}", k.fail_max_deg),
        )?;
        check(
            "knee.rest_deg",
            k.rest_deg,
            k.rest_deg > k.fail_min_deg && k.rest_deg < k.fail_max_deg,
            "must lie inside the failure range (fail_min_deg, fail_max_deg)",
        )?;
        let h = &self.hip;
        check("hip.kp", h.kp, h.kp >= 0.0 && h.kp <= 1e5, "must be in [0, 1e5] N·m/rad")?;
        check("hip.kd", h.kd, h.kd >= 0.0 && h.kd <= 1e3, "must be in [0, 1e3] N·m·s/rad")?;
        check(
            "hip.amplitude_deg",
            h.amplitude_deg,
            h.amplitude_deg >= 0.0 && h.amplitude_deg <= 180.0,
            "must be in [0, 180] degrees",
        )?;
        check("hip.offset_deg", h.offset_deg, h.offset_deg.abs() <= 180.0, "must be in [−180, 180] degrees")?;
        check("hip.phase_deg", h.phase_deg, h.phase_deg.abs() <= 360.0, "must be in [−360, 360] degrees")?;
        check("hip.delay_s", h.delay_s, (0.0..=0.5).contains(&h.delay_s), "must be in [0, 0.5] s")?;
        if let Some(t) = h.torque_limit {
            check("hip.torque_limit", t, t > 0.0 && t <= 1e5, "must be in (0, 1e5] N·m (omit it for no limit)")?;
        }
        let gr = &self.ground;
        check("ground.a", gr.a, gr.a > 0.0 && gr.a <= 1e15, "must be in (0, 1e15] N/m³")?;
        check("ground.b", gr.b, gr.b >= 0.0 && gr.b <= 1e4, "must be in [0, 1e4] s/m")?;
        check("ground.mu_slide", gr.mu_slide, gr.mu_slide >= 0.0 && gr.mu_slide <= 10.0, "must be in [0, 10]")?;
        check(
            "ground.mu_stick",
            gr.mu_stick,
            gr.mu_stick >= gr.mu_slide && gr.mu_stick <= 10.0,
            &format!("must be in [mu_slide = {}, 10]", gr.mu_slide),
        )?;
        check("ground.gravity", gr.gravity, gr.gravity > 0.0 && gr.gravity <= 1e3, "must be in (0, 1000] m/s²")?;
        let s = &self.solver;
        check("solver.rtol", s.rtol, s.rtol >= 1e-14 && s.rtol <= 1e-2, "must be in [1e-14, 1e-2]")?;
        check("solver.atol", s.atol, s.atol > 0.0 && s.atol <= 1e-2, "must be in (0, 1e-2]")?;
        check("solver.max_step", s.max_step, s.max_step > 0.0 && s.max_step <= 0.1, "must be in (0, 0.1] s")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_values() {
        let p = RobotParams::default();
        assert_eq!((p.geometry.l0, p.geometry.l1, p.geometry.l2, p.geometry.l3), (0.150, 0.030, 0.030, 0.120));
        assert!((p.mass.mb + p.mass.m1 + p.mass.m2 - 0.80).abs() < 1e-12);
        assert_eq!((p.knee.rest_deg, p.knee.k, p.knee.d), (120.0, 600.0, 10.0));
        assert_eq!((p.ground.a, p.ground.b, p.ground.mu_slide, p.ground.mu_stick), (2.5e5, 3.3, 0.5, 0.6));
        assert_eq!((p.hip.kp, p.hip.kd, p.hip.amplitude_deg, p.hip.offset_deg), (15.0, 0.01, 35.0, 40.0));
    }

    #[test]
    fn a_subset_overrides_and_rods_fill_in() {
        let p = RobotParams::from_toml_str("[mass]\nmb = 0.6\n[geometry]\nl3 = 0.1\n").unwrap();
        assert_eq!(p.mass.mb, 0.6);
        assert_eq!(p.mass.c1, Some(0.05));
        assert!((p.mass.i1.unwrap() - 0.11 * 0.01 / 12.0).abs() < 1e-15);
        // The keys not given keep the default preset's values, not the struct's defaults.
        assert_eq!(p.knee, RobotParams::preset(DEFAULT_PRESET).unwrap().knee);
        assert_eq!(p.preset, DEFAULT_PRESET);
    }

    #[test]
    fn a_robot_file_overrides_the_preset_in_use() {
        let text = "[mass]\nmb = 0.58\n";
        for name in ["paper", "calibrated"] {
            let p = RobotParams::from_toml_over(Some(name), text).unwrap();
            let base = RobotParams::preset(name).unwrap();
            assert_eq!(p, base, "a file repeating a value changes nothing over {name}");
            assert_eq!(p.preset, name);
        }
        let p = RobotParams::from_toml_str("preset = \"paper\"\n[knee]\nk_stop = 100.0\n").unwrap();
        assert_eq!((p.preset.as_str(), p.knee.flex_stop_deg, p.knee.k_stop), ("paper", 118.0, 100.0));
        let e = RobotParams::from_toml_over(Some("calibrated"), "preset = \"paper\"\n").unwrap_err().to_string();
        assert!(e.contains("preset") && e.contains("paper") && e.contains("calibrated"), "{e}");
        let e = RobotParams::from_toml_str("preset = \"nope\"\n").unwrap_err().to_string();
        assert!(e.contains("nope"), "{e}");
    }

    proptest::proptest! {
        /// Any text, and any value in any known key, gives a parse or a clear error, never a panic.
        #[test]
        fn arbitrary_input_never_panics(text in ".{0,200}", key in 0usize..6, value in proptest::num::f64::ANY) {
            let _ = RobotParams::from_toml_str(&text);
            let keys = ["geometry.l0", "mass.mb", "knee.flex_stop_deg", "hip.kp", "ground.mu_stick", "solver.rtol"];
            let json = serde_json::Number::from_f64(value).map_or(serde_json::Value::Null, serde_json::Value::Number);
            if let Ok(p) = RobotParams::default().with_overrides(&[(keys[key].into(), json)]) {
                proptest::prop_assert!(p.validate().is_ok());
            }
        }
    }

    #[test]
    fn presets_keep_every_stated_value() {
        let (p, c) = (RobotParams::preset("paper").unwrap(), RobotParams::preset("calibrated").unwrap());
        assert_eq!(
            (&p.geometry, &p.mass, &p.hip, &p.ground, &p.solver),
            (&c.geometry, &c.mass, &c.hip, &c.ground, &c.solver)
        );
        // Table I and the Appendix: rest angle, spring constant and damping.
        assert_eq!((c.knee.rest_deg, c.knee.k, c.knee.d), (120.0, 600.0, 10.0));
        assert_ne!(p.knee.flex_stop_deg, c.knee.flex_stop_deg);
        assert!(RobotParams::preset("nope").unwrap_err().to_string().contains("calibrated"));
    }

    #[test]
    fn overrides_by_field_name() {
        let p = RobotParams::default();
        let q = p
            .with_overrides(&[("mb".into(), serde_json::json!(0.6)), ("knee.k".into(), serde_json::json!(6000.0))])
            .unwrap();
        assert_eq!((q.mass.mb, q.knee.k), (0.6, 6000.0));
        let e = p.with_overrides(&[("stiffness".into(), serde_json::json!(1.0))]).unwrap_err().to_string();
        assert!(e.contains("stiffness"), "{e}");
        let e = p.with_overrides(&[("mu_slide".into(), serde_json::json!(0.9))]).unwrap_err().to_string();
        assert!(e.contains("mu_stick"), "{e}");
        assert!(p.with_overrides(&[("kp".into(), serde_json::json!("x"))]).is_err());
    }

    #[test]
    fn bad_values_name_the_key_and_value() {
        let cases = [
            ("[geometry]\nl0 = -0.1", "geometry.l0", "-0.1"),
            ("[ground]\nmu_slide = 0.7", "ground.mu_stick", "0.6"),
            ("[knee]\nflex_stop_deg = 100", "knee.flex_stop_deg", "100"),
            ("[knee]\next_stop_deg = 140", "knee.ext_stop_deg", "140"),
            ("[mass]\nm1 = nan", "mass.m1", "NaN"),
            ("[solver]\nrtol = 0.5", "solver.rtol", "0.5"),
        ];
        for (text, key, value) in cases {
            let msg = RobotParams::from_toml_str(text).unwrap_err().to_string();
            assert!(msg.contains(key) && msg.contains(value), "{text:?} gave {msg}");
        }
        for (text, key) in
            [("[knee]\nstiffness = 3", "stiffness"), ("[hip]\nkp = \"high\"", "kp"), ("colour = 1", "colour")]
        {
            let msg = RobotParams::from_toml_str(text).unwrap_err().to_string();
            assert!(msg.contains(key), "{text:?} gave {msg}");
        }
    }
}
