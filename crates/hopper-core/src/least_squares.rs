//! The core's one least-squares fitter: bounded Levenberg–Marquardt with a forward-difference
//! Jacobian, an optional prior toward a centre and optional restart points.
//!
//! Both fits of the project use it: the adapting controller's re-fit of its model to the cycles
//! it observed ([`crate::policy::Adaptive`]) and the servo's identification of the hip's gains
//! and delay from a log of the leg swinging (`hopper.servo.identification`, through the Python
//! module's `least_squares`). The problem is a function from the parameters to a vector of
//! residuals; the fit minimises the sum of their squares plus, with a prior, `weight²·Σ((xᵢ −
//! centreᵢ)/scaleᵢ)²`. Every step is taken in units of each parameter's `scale` (its typical
//! change): the normal equations are `(JᵀJ + w²I + λ·diag(JᵀJ + w²I)) δ = −(Jᵀr + w²(x − c)/s)`
//! with `J` per unit of scale, and the trial point `x + s·δ` is clipped into the bounds. A trial
//! that lowers the cost is accepted and λ divided by 3 (at least 10⁻⁶), else λ is multiplied by
//! 4; λ starts at 10⁻².
//!
//! No crate of the ecosystem fitted both uses: `levenberg-marquardt` (rust-cv, MINPACK's
//! algorithm on nalgebra) has no bounds, prior or restarts, and takes a newer nalgebra than the
//! workspace's.

use nalgebra::{DMatrix, DVector};

use crate::error::CoreError;

/// A pull of the parameters toward `centre`: `weight²·Σ((xᵢ − centreᵢ)/scaleᵢ)²` joins the
/// cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    /// Weight per unit of scale (dimensionless; 0: no pull).
    pub weight: f64,
    /// The centre, one value per parameter, in their units.
    pub centre: Vec<f64>,
}

/// How to fit: per-parameter scales, bounds and difference steps, and when to stop.
#[derive(Debug, Clone, PartialEq)]
pub struct LeastSquares {
    /// Typical change of each parameter, in its unit: steps, damping, the prior and the
    /// Jacobian ([`Solution::jacobian`]) are in these units.
    pub scale: Vec<f64>,
    /// Lowest value of each parameter, in its unit.
    pub lower: Vec<f64>,
    /// Highest value of each parameter, in its unit.
    pub upper: Vec<f64>,
    /// Absolute part of each parameter's forward-difference step, in its unit: the step is
    /// `max(step_abs, step_rel·|x|)`, taken downward where `x + step` is above the upper bound.
    pub step_abs: Vec<f64>,
    /// Relative part of each parameter's forward-difference step (dimensionless).
    pub step_rel: Vec<f64>,
    /// Levenberg–Marquardt iterations at most, each a Jacobian and one trial point.
    pub iterations: usize,
    /// Sum of squared residuals (the prior left out) at or below which the fit stops.
    pub converged: f64,
    /// The fit stops after an accepted trial that lowers the cost (the prior included) by at
    /// most `ftol` of itself (0: never).
    pub ftol: f64,
    /// The fit stops once a step is shorter than `xtol` in units of scale, Euclidean (0: never).
    pub xtol: f64,
    /// The pull toward a centre (`None`: none).
    pub prior: Option<Prior>,
    /// Points to start from instead, in the parameters' units: where the mean squared residual
    /// per entry at the start is above `restart_above`, the cost (the prior included) is
    /// evaluated at each, and the fit starts from the cheapest of these and the start.
    pub restarts: Vec<Vec<f64>>,
    /// Mean squared residual per entry above which the restart points are tried.
    pub restart_above: f64,
}

/// What a fit found.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The parameters, in their units.
    pub x: Vec<f64>,
    /// The residuals there.
    pub residuals: DVector<f64>,
    /// Sum of squared residuals there (the prior left out).
    pub cost: f64,
    /// The residuals' Jacobian there per unit of scale (the last one computed where no step
    /// was accepted after it; zeros where the residuals are all zero).
    pub jacobian: DMatrix<f64>,
    /// Iterations taken.
    pub iterations: usize,
    /// Residual evaluations, differences and restart points included.
    pub evaluations: usize,
}

impl LeastSquares {
    /// Checks the settings for `n` parameters; errors name the field (`least_squares.scale`).
    pub fn validate(&self, n: usize) -> Result<(), CoreError> {
        let lens = [
            ("scale", self.scale.len()),
            ("lower", self.lower.len()),
            ("upper", self.upper.len()),
            ("step_abs", self.step_abs.len()),
            ("step_rel", self.step_rel.len()),
        ];
        for (name, len) in lens {
            if len != n {
                return Err(CoreError::invalid(
                    &format!("least_squares.{name}"),
                    len,
                    &format!("values: must be one per parameter ({n})"),
                ));
            }
        }
        for i in 0..n {
            let (s, lo, hi) = (self.scale[i], self.lower[i], self.upper[i]);
            if !(s.is_finite() && s > 0.0) {
                return Err(CoreError::invalid(&format!("least_squares.scale[{i}]"), s, "must be finite and > 0"));
            }
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(CoreError::invalid(
                    &format!("least_squares.lower[{i}]"),
                    lo,
                    &format!("must be finite and below upper[{i}] = {hi}"),
                ));
            }
            let (a, r) = (self.step_abs[i], self.step_rel[i]);
            if !(a.is_finite() && r.is_finite() && a >= 0.0 && r >= 0.0 && a + r > 0.0) {
                return Err(CoreError::invalid(
                    &format!("least_squares.step_abs[{i}]"),
                    a,
                    &format!("and step_rel[{i}] = {r} must be finite, ≥ 0 and not both 0"),
                ));
            }
        }
        if !(1..=10_000).contains(&self.iterations) {
            return Err(CoreError::invalid("least_squares.iterations", self.iterations, "must be in 1..=10000"));
        }
        for (name, v) in [
            ("converged", self.converged),
            ("ftol", self.ftol),
            ("xtol", self.xtol),
            ("restart_above", self.restart_above),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::invalid(&format!("least_squares.{name}"), v, "must be finite and ≥ 0"));
            }
        }
        if let Some(p) = &self.prior {
            if !(p.weight.is_finite() && p.weight >= 0.0) {
                return Err(CoreError::invalid("least_squares.prior.weight", p.weight, "must be finite and ≥ 0"));
            }
            if p.centre.len() != n {
                return Err(CoreError::invalid(
                    "least_squares.prior.centre",
                    p.centre.len(),
                    &format!("values: must be one per parameter ({n})"),
                ));
            }
        }
        if let Some(r) = self.restarts.iter().find(|r| r.len() != n) {
            return Err(CoreError::invalid(
                "least_squares.restarts",
                r.len(),
                &format!("values in a point: must be one per parameter ({n})"),
            ));
        }
        Ok(())
    }

    /// Minimises the sum of squares of `residuals` (a function of the parameters, in their
    /// units, to a vector of the same length at every point) from `x0`, clipped into the bounds.
    /// An error of `residuals` ends the fit with it; settings that do not fit `x0` are a
    /// [`CoreError`] turned into `E`.
    pub fn minimize<E: From<CoreError>>(
        &self,
        x0: &[f64],
        mut residuals: impl FnMut(&[f64]) -> Result<DVector<f64>, E>,
    ) -> Result<Solution, E> {
        let n = x0.len();
        self.validate(n)?;
        let scale = DVector::from_column_slice(&self.scale);
        let (w2, centre) = match &self.prior {
            Some(p) => (p.weight.powi(2), DVector::from_column_slice(&p.centre)),
            None => (0.0, DVector::zeros(n)),
        };
        let clip = |t: &mut DVector<f64>| {
            for i in 0..n {
                t[i] = t[i].clamp(self.lower[i], self.upper[i]);
            }
        };
        let prior_cost = |t: &DVector<f64>| w2 * (t - &centre).component_div(&scale).norm_squared();
        let mut evaluations = 0;
        let mut eval = |t: &DVector<f64>| {
            evaluations += 1;
            let r = residuals(t.as_slice())?;
            Ok::<_, E>(r)
        };
        let mut theta = DVector::from_column_slice(x0);
        clip(&mut theta);
        let mut r = eval(&theta)?;
        let len = r.len();
        let mut cost = r.norm_squared();
        if cost > self.restart_above * len as f64 {
            for t in &self.restarts {
                let mut t = DVector::from_column_slice(t);
                clip(&mut t);
                let rt = eval(&t)?;
                if rt.len() != len {
                    return Err(length_changed(len, rt.len()).into());
                }
                let ct = rt.norm_squared();
                if ct + prior_cost(&t) < cost + prior_cost(&theta) {
                    (theta, r, cost) = (t, rt, ct);
                }
            }
        }
        let mut lambda = 1e-2;
        let mut jac = None;
        let mut iterations = 0;
        while iterations < self.iterations {
            if cost <= self.converged {
                break;
            }
            iterations += 1;
            let j = self.jacobian(&theta, &r, &mut eval)?;
            let dev = (&theta - &centre).component_div(&scale);
            let mut a = j.transpose() * &j + DMatrix::identity(n, n) * w2;
            let g = j.transpose() * &r + dev * w2;
            let diag = a.diagonal();
            for i in 0..n {
                a[(i, i)] += lambda * diag[i].max(1e-12);
            }
            let step = a.lu().solve(&(-g)).unwrap_or_else(|| DVector::zeros(n));
            let mut trial = &theta + step.component_mul(&scale);
            clip(&mut trial);
            let rt = eval(&trial)?;
            if rt.len() != len {
                return Err(length_changed(len, rt.len()).into());
            }
            let ct = rt.norm_squared();
            let (before, after) = (cost + prior_cost(&theta), ct + prior_cost(&trial));
            let small_step = step.norm() < self.xtol;
            if after < before {
                (theta, r, cost) = (trial, rt, ct);
                lambda = (lambda / 3.0).max(1e-6);
                jac = None;
                if before - after <= self.ftol * before || small_step {
                    break;
                }
            } else {
                lambda *= 4.0;
                jac = Some(j);
                if small_step {
                    break;
                }
            }
        }
        let jacobian = match jac {
            Some(j) => j,
            None if cost == 0.0 => DMatrix::zeros(len, n),
            None => self.jacobian(&theta, &r, &mut eval)?,
        };
        Ok(Solution { x: theta.as_slice().to_vec(), residuals: r, cost, jacobian, iterations, evaluations })
    }
}

impl LeastSquares {
    /// The Jacobian of the residuals at `theta` (residuals `r0` there, `eval` the residual
    /// function) by forward differences, per unit of scale.
    fn jacobian<E: From<CoreError>>(
        &self,
        theta: &DVector<f64>,
        r0: &DVector<f64>,
        eval: &mut impl FnMut(&DVector<f64>) -> Result<DVector<f64>, E>,
    ) -> Result<DMatrix<f64>, E> {
        let n = theta.len();
        let mut j = DMatrix::zeros(r0.len(), n);
        for c in 0..n {
            let mut h = self.step_abs[c].max(self.step_rel[c] * theta[c].abs());
            if theta[c] + h > self.upper[c] {
                h = -h;
            }
            let mut t = theta.clone();
            t[c] = (theta[c] + h).clamp(self.lower[c], self.upper[c]);
            let rt = eval(&t)?;
            if rt.len() != r0.len() {
                return Err(length_changed(r0.len(), rt.len()).into());
            }
            j.set_column(c, &((rt - r0) * (self.scale[c] / h)));
        }
        Ok(j)
    }
}

/// The error of a residual function whose length changed between two points.
fn length_changed(before: usize, now: usize) -> CoreError {
    CoreError::invalid("least_squares residuals", now, &format!("entries: the first point gave {before}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Settings for `n` parameters: scale 1, bounds ±100, steps 10⁻⁷ relative (10⁻⁷ at least).
    fn settings(n: usize) -> LeastSquares {
        LeastSquares {
            scale: vec![1.0; n],
            lower: vec![-100.0; n],
            upper: vec![100.0; n],
            step_abs: vec![1e-7; n],
            step_rel: vec![1e-7; n],
            iterations: 100,
            converged: 0.0,
            ftol: 1e-15,
            xtol: 1e-12,
            prior: None,
            restarts: vec![],
            restart_above: 0.0,
        }
    }

    /// y = a·exp(−b·t) at 20 times over 2 s, from a = 2.5, b = 1.3 (the known parameters).
    fn decay(x: &[f64]) -> Result<DVector<f64>, CoreError> {
        Ok(DVector::from_iterator(
            20,
            (0..20).map(|i| {
                let t = 0.1 * i as f64;
                x[0] * (-x[1] * t).exp() - 2.5 * (-1.3 * t).exp()
            }),
        ))
    }

    #[test]
    fn it_recovers_known_parameters_of_a_decay() {
        let s = settings(2).minimize(&[1.0, 0.5], decay).unwrap();
        assert!((s.x[0] - 2.5).abs() < 1e-9 && (s.x[1] - 1.3).abs() < 1e-9, "{:?}", s);
        assert!(s.cost < 1e-20, "{}", s.cost);
        // With data off the model (cost > 0), the Jacobian at the fit: ∂r/∂a = exp(−b·t),
        // ∂r/∂b = −a·t·exp(−b·t), per unit of scale.
        let off = |x: &[f64]| decay(x).map(|r| r + DVector::from_fn(20, |i, _| 1e-3 * (0.7 * i as f64).sin()));
        let s = settings(2).minimize(&[1.0, 0.5], off).unwrap();
        assert!(s.cost > 1e-9 && (s.x[0] - 2.5).abs() < 0.01, "{s:?}");
        for i in 0..20 {
            let (t, a, b) = (0.1 * i as f64, s.x[0], s.x[1]);
            assert!((s.jacobian[(i, 0)] - (-b * t).exp()).abs() < 1e-5, "{}", s.jacobian);
            assert!((s.jacobian[(i, 1)] + a * t * (-b * t).exp()).abs() < 1e-5, "{}", s.jacobian);
        }
    }

    #[test]
    fn a_bound_holds_and_a_prior_pulls() {
        // b may not exceed 1: the fit ends on the bound, a compensating.
        let mut s = settings(2);
        s.upper[1] = 1.0;
        let fit = s.minimize(&[1.0, 0.5], decay).unwrap();
        assert_eq!(fit.x[1], 1.0);
        assert!(fit.cost > 1e-6, "{fit:?}");
        // A heavy prior on a at 1 keeps it near 1 where the data want 2.5; none leaves it free.
        let mut s = settings(2);
        s.prior = Some(Prior { weight: 100.0, centre: vec![1.0, 1.3] });
        let fit = s.minimize(&[1.0, 0.5], decay).unwrap();
        assert!((fit.x[0] - 1.0).abs() < 0.01, "{fit:?}");
        // Where the start is far off, the cheapest restart point is where it starts.
        let mut s = settings(2);
        (s.iterations, s.restart_above) = (1, 1e-3);
        s.restarts = vec![vec![0.0, 0.0], vec![2.4, 1.3]];
        let fit = s.minimize(&[50.0, 50.0], decay).unwrap();
        assert!((fit.x[0] - 2.5).abs() < 0.05, "{fit:?}");
        assert!(fit.evaluations > 3 + 2);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |s: LeastSquares| s.minimize(&[1.0, 0.5], decay).unwrap_err().to_string();
        let mut s = settings(2);
        s.scale = vec![1.0];
        assert!(bad(s).contains("least_squares.scale = 1"));
        let mut s = settings(2);
        s.lower[1] = 200.0;
        assert!(bad(s).contains("least_squares.lower[1] = 200"));
        let mut s = settings(2);
        s.step_abs[0] = 0.0;
        s.step_rel[0] = 0.0;
        assert!(bad(s).contains("least_squares.step_abs[0]"));
        let mut s = settings(2);
        s.ftol = f64::NAN;
        assert!(bad(s).contains("least_squares.ftol = NaN"));
        let changing = |x: &[f64]| Ok::<_, CoreError>(DVector::from_element(if x[0] == 1.0 { 3 } else { 2 }, x[0]));
        let e = settings(2).minimize(&[1.0, 0.5], changing).unwrap_err().to_string();
        assert!(e.contains("least_squares residuals"), "{e}");
    }
}
