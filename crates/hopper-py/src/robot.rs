//! `Robot` and `Terrain`: validated core values behind Python objects.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::terrain::Edge;
use hopper_core::{report, RobotParams};

use crate::convert::{overrides, read_text};
use crate::error::{Error, Result};

/// The robot's parameters (every value of the paper's Table I and Appendix, and the
/// reconstruction's choices). `Robot(**overrides)` starts from the default preset.
#[pyclass(module = "hopper._hopper", frozen)]
#[derive(Clone)]
pub struct Robot {
    pub params: RobotParams,
}

#[pymethods]
impl Robot {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let params = robot_params(None)?.with_overrides(&overrides(kwargs)?)?;
        Ok(Robot { params })
    }

    /// A named preset: "paper" or "calibrated".
    #[staticmethod]
    fn preset(name: &str) -> Result<Self> {
        Ok(Robot { params: RobotParams::preset(name)? })
    }

    /// Reads `robot.toml`: its keys override `preset` (None: the file's own `preset = NAME`,
    /// else the default preset), as `hopper --robot FILE [--preset NAME]` does.
    #[staticmethod]
    #[pyo3(signature = (path, preset = None))]
    fn from_toml(path: PathBuf, preset: Option<&str>) -> Result<Self> {
        let text = read_text(&path)?;
        let params = RobotParams::from_toml_over(preset, &text).map_err(|e| Error::from(e).within(path.display()))?;
        Ok(Robot { params })
    }

    /// Parses `robot.toml` text over `preset`, as [`Robot::from_toml`] does.
    #[staticmethod]
    #[pyo3(signature = (text, preset = None))]
    fn from_toml_str(text: &str, preset: Option<&str>) -> Result<Self> {
        Ok(Robot { params: RobotParams::from_toml_over(preset, text)? })
    }

    /// A copy with some parameters changed: `robot.replace(mb=0.6)`.
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        Ok(Robot { params: self.params.with_overrides(&overrides(kwargs)?)? })
    }

    /// Every parameter as JSON, grouped in sections as in `robot.toml`.
    fn to_json(&self) -> String {
        report::to_json(&self.params)
    }

    fn __repr__(&self) -> String {
        format!("Robot(name={:?})", self.params.name)
    }

    /// Pickling and `copy.deepcopy`: the robot is rebuilt from its JSON (`to_json`).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((py.get_type::<Robot>().getattr("_from_json")?, (self.to_json(),)))
    }

    /// The inverse of `to_json`, checked as a robot file is (`ValueError` naming the fault).
    #[staticmethod]
    fn _from_json(text: &str) -> Result<Self> {
        let params: RobotParams = serde_json::from_str(text).map_err(|e| Error::value(format!("robot JSON: {e}")))?;
        params.validate()?;
        Ok(Robot { params })
    }
}

/// A seeded robot distribution for domain randomisation (`[[parameter]]` tables of robot keys,
/// each a `scale` or absolute `value` drawn `uniform = [low, high]` or `normal = [mean, sd]`;
/// docs/robustness.md) around a nominal robot. `sample(seed, index)` gives the same robot on
/// any machine, the one `hopper optimize --robot-distribution` plays.
#[pyclass(module = "hopper._hopper", frozen)]
#[derive(Clone)]
pub struct RobotDistribution {
    pub distribution: hopper_core::distribution::RobotDistribution,
    pub nominal: RobotParams,
}

#[pymethods]
impl RobotDistribution {
    /// Parses a distribution file's text around `robot` (default: the default preset);
    /// `ValueError` naming the parameter and the key or bound.
    #[new]
    #[pyo3(signature = (text, robot = None))]
    fn new(text: &str, robot: Option<Robot>) -> Result<Self> {
        let nominal = robot_params(robot.as_ref())?;
        let distribution = hopper_core::distribution::RobotDistribution::from_toml_str(text, &nominal)?;
        Ok(RobotDistribution { distribution, nominal })
    }

    /// Reads a distribution file (`OSError` if unreadable, `ValueError` naming the path if bad).
    #[staticmethod]
    #[pyo3(signature = (path, robot = None))]
    fn from_toml(path: PathBuf, robot: Option<Robot>) -> Result<Self> {
        let text = read_text(&path)?;
        RobotDistribution::new(&text, robot).map_err(|e| e.within(path.display()))
    }

    /// Robot `index` of `seed` (ints ≥ 0): the nominal robot, or `robot` when given, with
    /// this robot's draws applied.
    #[pyo3(signature = (seed, index = 0, robot = None))]
    fn sample(&self, seed: u64, index: u64, robot: Option<Robot>) -> Result<Robot> {
        let nominal = robot.map_or_else(|| self.nominal.clone(), |r| r.params);
        Ok(Robot { params: self.distribution.sample(&nominal, seed, index)? })
    }

    /// The draws of robot `index` of `seed`, one per parameter in the file's order.
    #[pyo3(signature = (seed, index = 0))]
    fn draws(&self, seed: u64, index: u64) -> Vec<f64> {
        self.distribution.draws(seed, index)
    }

    /// The nominal robot.
    #[getter]
    fn robot(&self) -> Robot {
        Robot { params: self.nominal.clone() }
    }

    /// The distribution as JSON (as a campaign's `config.robot_distribution` records it).
    fn to_json(&self) -> String {
        report::to_json(&self.distribution)
    }

    fn __repr__(&self) -> String {
        format!("RobotDistribution({} parameters)", self.distribution.parameter.len())
    }
}

/// The robot's parameters, or the default preset's.
pub fn robot_params(robot: Option<&Robot>) -> Result<RobotParams> {
    match robot {
        Some(r) => Ok(r.params.clone()),
        None => Ok(RobotParams::preset(hopper_core::params::DEFAULT_PRESET)?),
    }
}

/// Piecewise-constant ground: level 0, then edges `(x, height)` in m.
#[pyclass(module = "hopper._hopper", frozen)]
#[derive(Clone)]
pub struct Terrain {
    pub terrain: hopper_core::Terrain,
}

#[pymethods]
impl Terrain {
    /// Flat ground at height 0.
    #[staticmethod]
    fn flat() -> Self {
        Terrain { terrain: hopper_core::Terrain::flat() }
    }

    /// Edges `[(x, height), …]` in m: from each `x` on the ground is at `height`.
    #[staticmethod]
    #[pyo3(signature = (edges, name = "edges"))]
    fn edges(edges: Vec<(f64, f64)>, name: &str) -> Result<Self> {
        let edges = edges.into_iter().map(|(x, height)| Edge { x, height }).collect();
        Ok(Terrain { terrain: hopper_core::Terrain::new(name, edges)? })
    }

    /// [`Terrain::edges`] by its older name (its default `name` "steps", as before).
    #[staticmethod]
    #[pyo3(signature = (steps, name = "steps"))]
    fn steps(steps: Vec<(f64, f64)>, name: &str) -> Result<Self> {
        Terrain::edges(steps, name)
    }

    /// The paper's Fig. 7 course: three steps of `height` m at x = 0.6, 1.2, 1.8 m.
    #[staticmethod]
    fn three_steps(height: f64) -> Result<Self> {
        Ok(Terrain { terrain: hopper_core::Terrain::three_steps(height)? })
    }

    /// A terrain from the seeded generator, the same as `hopper terrain random` with the same
    /// settings: `kind` steps, stairs, pits, mixed or paper-steps; unset settings take the
    /// generator's defaults (docs/terrains in `hopper_core::terrain::RandomTerrain`). `seed` is
    /// an int in 0..=2^64 − 1 (default 0), `count` ≥ 0: else `ValueError` naming them.
    // Python keyword arguments, not a Rust API: the count is the user's interface.
    #[allow(clippy::too_many_arguments)]
    #[staticmethod]
    #[pyo3(signature = (seed = None, kind = "mixed", count = None, max_height = None, min_gap = None, max_gap = None, start = None, height = None))]
    fn random(
        seed: Option<&Bound<'_, PyAny>>,
        kind: &str,
        count: Option<i64>,
        max_height: Option<f64>,
        min_gap: Option<f64>,
        max_gap: Option<f64>,
        start: Option<f64>,
        height: Option<f64>,
    ) -> Result<Self> {
        use hopper_core::terrain::{RandomKind, RandomTerrain};
        let d = RandomTerrain::default();
        let spec = RandomTerrain {
            kind: RandomKind::parse(kind)?,
            count: count.map(|n| crate::convert::count("count", n)).transpose()?.unwrap_or(d.count),
            max_height: max_height.unwrap_or(d.max_height),
            min_gap: min_gap.unwrap_or(d.min_gap),
            max_gap: max_gap.unwrap_or(d.max_gap),
            start: start.unwrap_or(d.start),
            height: height.unwrap_or(d.height),
        };
        Ok(Terrain { terrain: spec.generate(seed.map(crate::convert::seed_value).transpose()?.unwrap_or(0))? })
    }

    /// Pickling and `copy.deepcopy`: the terrain is rebuilt from its JSON.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((py.get_type::<Terrain>().getattr("_from_json")?, (report::to_json(&self.terrain),)))
    }

    /// The inverse of `to_json`, checked as a terrain file is (`ValueError` naming the fault).
    #[staticmethod]
    fn _from_json(text: &str) -> Result<Self> {
        let terrain: hopper_core::Terrain =
            serde_json::from_str(text).map_err(|e| Error::value(format!("terrain JSON: {e}")))?;
        terrain.validate()?;
        Ok(Terrain { terrain })
    }

    /// The terrain as `terrain.toml` text (what `hopper terrain random --out` writes).
    fn to_toml(&self) -> String {
        self.terrain.to_toml_string()
    }

    /// Reads `terrain.toml`.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> Result<Self> {
        let text = read_text(&path)?;
        let terrain = hopper_core::Terrain::from_toml_str(&text).map_err(|e| Error::from(e).within(path.display()))?;
        Ok(Terrain { terrain })
    }

    /// Parses `terrain.toml` text.
    #[staticmethod]
    fn from_toml_str(text: &str) -> Result<Self> {
        Ok(Terrain { terrain: hopper_core::Terrain::from_toml_str(text)? })
    }

    /// Ground height under `x` (m), m.
    fn height(&self, x: f64) -> f64 {
        self.terrain.height(x)
    }

    /// The terrain as JSON.
    fn to_json(&self) -> String {
        report::to_json(&self.terrain)
    }

    fn __repr__(&self) -> String {
        format!("Terrain(name={:?}, edges={})", self.terrain.name, self.terrain.edges.len())
    }
}
