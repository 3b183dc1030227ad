//! Servo identification's model from Python (`hopper.servo.identify`): eq. 5 through a run of
//! cycles over arrays ([`hopper_core::hip::CycleTarget`]) and the leg swinging in the air about
//! a held hip ([`hopper_core::swing::SwingingLeg`]), so the fit simulates the core's leg; and the
//! core's least-squares fitter ([`hopper_core::least_squares`]), the one the adapting controller
//! re-fits its model with, so the fit is the core's too.

use nalgebra::DVector;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hopper_core::hip::CycleTarget;
use hopper_core::least_squares::LeastSquares;

use crate::error::Result;
use crate::robot::Robot;

/// An array of values, one per time.
type Values<'py> = Bound<'py, PyArray1<f64>>;

/// Eq. 5 through a run of motor cycles as a function of time since the first began, clipped to
/// the servo's angle limits ([`CycleTarget`]).
#[pyclass(module = "hopper._hopper", frozen)]
pub struct HipTarget {
    inner: CycleTarget,
}

#[pymethods]
impl HipTarget {
    /// The target through `frequencies_hz` (one cycle each, Hz) of amplitude A, offset B and
    /// cycle-start phase φ0 (rad), clipped to `[min_angle_rad, max_angle_rad]`. ValueError
    /// naming the field for a bad value.
    #[new]
    #[pyo3(signature = (frequencies_hz, amplitude_rad, offset_rad, phase_rad, min_angle_rad, max_angle_rad))]
    fn new(
        frequencies_hz: Vec<f64>,
        amplitude_rad: f64,
        offset_rad: f64,
        phase_rad: f64,
        min_angle_rad: f64,
        max_angle_rad: f64,
    ) -> Result<Self> {
        let inner =
            CycleTarget::new(offset_rad, amplitude_rad, phase_rad, &frequencies_hz, min_angle_rad, max_angle_rad)?;
        Ok(HipTarget { inner })
    }

    /// θd (rad) and θ̇d (rad/s) at the times `t` (s since the first cycle began), as arrays.
    fn __call__<'py>(&self, py: Python<'py>, t: PyReadonlyArray1<'py, f64>) -> Result<(Values<'py>, Values<'py>)> {
        let (angle, rate): (Vec<f64>, Vec<f64>) = t.as_array().iter().map(|&ti| self.inner.at(ti)).unzip();
        Ok((angle.into_pyarray(py), rate.into_pyarray(py)))
    }
}

/// The leg of a robot as a rigid pendulum about a held hip, its knee at the rest angle
/// ([`hopper_core::swing::SwingingLeg`]).
#[pyclass(module = "hopper._hopper", frozen)]
pub struct SwingingLeg {
    inner: hopper_core::swing::SwingingLeg,
}

#[pymethods]
impl SwingingLeg {
    /// The leg of `robot`.
    #[new]
    fn new(robot: &Robot) -> Result<Self> {
        Ok(SwingingLeg { inner: hopper_core::swing::SwingingLeg::new(&robot.params)? })
    }

    /// Inertia about the hip, kg·m².
    #[getter]
    fn inertia(&self) -> f64 {
        self.inner.inertia()
    }

    /// Gravity torque about the hip at hip angle `theta1` (rad), N·m.
    fn gravity_torque(&self, theta1: f64) -> f64 {
        self.inner.gravity_torque(theta1)
    }

    /// RK4 stage points a response at times `t` (s) through gains `kp`, `kd` takes (compare
    /// with `HIP_RESPONSE_MAX_STAGES`).
    fn stages(&self, t: PyReadonlyArray1<'_, f64>, kp: f64, kd: f64) -> Result<u64> {
        Ok(self.inner.stages(t.as_slice().map_err(PyErr::from)?, kp, kd)?)
    }

    /// θ1 (rad) at the times `t` (s, increasing) of the leg driven by `target` through gains
    /// `kp` (N·m/rad), `kd` (N·m·s/rad) and the delay `delay_s` (s), starting at rest at
    /// `theta0` (rad) at `t[0]`; the GIL is released while it integrates.
    #[allow(clippy::too_many_arguments)]
    fn response<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
        target: &HipTarget,
        kp: f64,
        kd: f64,
        delay_s: f64,
        theta0: f64,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let t = t.as_slice().map_err(PyErr::from)?;
        let out = py.detach(|| self.inner.response(t, &target.inner, kp, kd, delay_s, theta0))?;
        Ok(out.into_pyarray(py))
    }
}

/// Minimises the sum of squares of `fun(x)` (a 1-D float64 array of the same length at every
/// point) from `x0` within `[lower, upper]` by the core's Levenberg–Marquardt
/// ([`LeastSquares`]): steps in units of `scale`, forward differences of `max(step_abs,
/// step_rel·|x|)`, at most `iterations`, stopping once an accepted step lowers the cost by at
/// most `ftol` of itself or a step is shorter than `xtol` in units of scale. Returns a dict:
/// `x`, `cost` (sum of squares), `residuals`, `iterations`, `evaluations`. ValueError naming
/// a bad setting; an exception of `fun` propagates.
#[pyfunction]
#[pyo3(signature = (fun, x0, *, lower, upper, scale, step_abs, step_rel, iterations=100, ftol=1e-10, xtol=1e-10))]
#[allow(clippy::too_many_arguments)]
fn least_squares<'py>(
    py: Python<'py>,
    fun: Bound<'py, PyAny>,
    x0: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    scale: Vec<f64>,
    step_abs: Vec<f64>,
    step_rel: Vec<f64>,
    iterations: usize,
    ftol: f64,
    xtol: f64,
) -> Result<Bound<'py, PyDict>> {
    let fitter = LeastSquares {
        scale,
        lower,
        upper,
        step_abs,
        step_rel,
        iterations,
        converged: 0.0,
        ftol,
        xtol,
        prior: None,
        restarts: vec![],
        restart_above: 0.0,
    };
    let solution = fitter.minimize(&x0, |x| {
        let out = fun.call1((x.to_vec().into_pyarray(py),))?;
        let r: PyReadonlyArray1<'_, f64> = out.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "least_squares: fun returned {}: expected a 1-D float64 array",
                out.get_type().name().map_or("?".into(), |n| n.to_string())
            ))
        })?;
        Ok::<_, crate::error::Error>(DVector::from_column_slice(r.as_slice().map_err(PyErr::from)?))
    })?;
    let d = PyDict::new(py);
    d.set_item("x", solution.x)?;
    d.set_item("cost", solution.cost)?;
    d.set_item("residuals", solution.residuals.as_slice().to_vec().into_pyarray(py))?;
    d.set_item("iterations", solution.iterations)?;
    d.set_item("evaluations", solution.evaluations)?;
    Ok(d)
}

/// Registers `HipTarget`, `SwingingLeg`, `least_squares` and `HIP_RESPONSE_MAX_STAGES`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(least_squares, m)?)?;
    m.add_class::<HipTarget>()?;
    m.add_class::<SwingingLeg>()?;
    m.add("HIP_RESPONSE_MAX_STAGES", hopper_core::swing::MAX_STAGES)
}
