//! Servo identification's model from Python (`hopper.servo.identify`): eq. 5 through a run of
//! cycles over arrays ([`hopper_core::hip::CycleTarget`]) and the leg swinging in the air about
//! a held hip ([`hopper_core::swing::SwingingLeg`]), so the fit simulates the core's leg.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use hopper_core::hip::CycleTarget;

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

/// Registers `HipTarget`, `SwingingLeg` and `HIP_RESPONSE_MAX_STAGES`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<HipTarget>()?;
    m.add_class::<SwingingLeg>()?;
    m.add("HIP_RESPONSE_MAX_STAGES", hopper_core::swing::MAX_STAGES)
}
