//! Our own explicit Runge–Kutta integrator: Dormand–Prince 5(4) with FSAL, an embedded error
//! estimate, PI step-size control, per-component tolerances, the method's own fourth-order
//! continuous extension (dense output) and event location on that dense output.
//!
//! Generic over any system of `N` first-order ODEs ([`OdeSystem`]); the stepping loop works on
//! fixed-size arrays and never allocates. Every failure (step-size underflow, too many steps, a
//! non-finite state) is returned as an [`OdeError`], never a panic or an endless loop.

mod dense;
mod events;
mod tableau;

pub use dense::DenseStep;
pub use events::{Direction, EventSet, EventSpec, NoEvents, MAX_EVENTS};

use tableau::*;

/// A system of `N` first-order ordinary differential equations `y' = f(t, y)`.
pub trait OdeSystem<const N: usize> {
    /// Writes `f(t, y)` into `dydt`. `t` in s.
    fn rhs(&self, t: f64, y: &[f64; N], dydt: &mut [f64; N]);
}

/// A system that is its own event set and evaluates both at one point for less than the two
/// apart (they share the state's kinematics). [`Dopri5::solve_hybrid`] asks it for the events
/// at the end of a step together with the step's last stage, which lies at the same point.
pub trait HybridSystem<const N: usize>: OdeSystem<N> + EventSet<N> {
    /// Writes `f(t, y)` into `dydt` and every event value at `(t, y)` into `events`: bit for bit
    /// what [`OdeSystem::rhs`] and [`EventSet::eval`] write.
    fn rhs_and_events(&self, t: f64, y: &[f64; N], dydt: &mut [f64; N], events: &mut [f64]);
}

/// Integrator settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Options<const N: usize> {
    /// Relative tolerance, per component.
    pub rtol: [f64; N],
    /// Absolute tolerance, per component, in the component's unit.
    pub atol: [f64; N],
    /// Largest step, s.
    pub h_max: f64,
    /// First step, s; `None` picks one from the problem (Hairer's heuristic).
    pub h_init: Option<f64>,
    /// Most attempted steps in one [`Dopri5::solve`] call before [`OdeError::TooManySteps`].
    pub max_steps: u64,
    /// Width of the time bracket at which event location stops, s (default 1e-12).
    pub event_tol: f64,
}

impl<const N: usize> Options<N> {
    /// The same scalar `rtol` and `atol` for every component; `h_max` in s.
    pub fn uniform(rtol: f64, atol: f64, h_max: f64) -> Self {
        Options { rtol: [rtol; N], atol: [atol; N], h_max, h_init: None, max_steps: 10_000_000, event_tol: 1e-12 }
    }

    fn validate(&self) -> Result<(), OdeError> {
        for i in 0..N {
            if !(self.rtol[i].is_finite() && self.rtol[i] > 0.0) {
                return Err(OdeError::InvalidOption(format!("rtol[{i}] = {}", self.rtol[i])));
            }
            if !(self.atol[i].is_finite() && self.atol[i] >= 0.0) {
                return Err(OdeError::InvalidOption(format!("atol[{i}] = {}", self.atol[i])));
            }
        }
        if !(self.h_max.is_finite() && self.h_max > 0.0) {
            return Err(OdeError::InvalidOption(format!("h_max = {}", self.h_max)));
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return Err(OdeError::InvalidOption(format!("h_init = {h}")));
            }
        }
        if self.max_steps == 0 {
            return Err(OdeError::InvalidOption("max_steps = 0".into()));
        }
        if !(self.event_tol.is_finite() && self.event_tol > 0.0) {
            return Err(OdeError::InvalidOption(format!("event_tol = {}", self.event_tol)));
        }
        Ok(())
    }
}

/// Why the integrator could not go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// An option is out of range; the text names it and its value.
    #[error("invalid integrator option: {0}")]
    InvalidOption(String),
    /// The step size fell below what the floating-point resolution at `t` allows.
    #[error("step size underflow at t = {t} s (h = {h:e} s)")]
    StepSizeUnderflow {
        /// Time reached, s.
        t: f64,
        /// The step size that was too small, s.
        h: f64,
    },
    /// More than [`Options::max_steps`] steps were attempted.
    #[error("more than {max} steps attempted (t = {t} s)")]
    TooManySteps {
        /// Time reached, s.
        t: f64,
        /// The limit.
        max: u64,
    },
    /// The state or its derivative stopped being finite.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// Time reached, s.
        t: f64,
    },
    /// The initial state, time or end time is not finite, or the end lies before the start.
    #[error("invalid start: {0}")]
    InvalidStart(String),
}

/// Work done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Evaluations of the right-hand side.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps (error estimate above tolerance).
    pub rejected: u64,
}

/// How a [`Dopri5::solve`] call ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop<const N: usize> {
    /// The end time was reached; the solver stands there.
    Reached,
    /// A terminal event was located; the solver stands at its time and state and must be
    /// restarted ([`Dopri5::start`]) before it can go on.
    Event {
        /// Index of the event in the [`EventSet`].
        index: usize,
        /// Located time, s.
        t: f64,
        /// State at that time.
        y: [f64; N],
    },
    /// The observer's [`Observer::cancelled`] said true after an accepted step: the solver
    /// stands at that step's end and may go on with another solve.
    Cancelled {
        /// Time the solver stands at, s.
        t: f64,
    },
}

/// Receives what the solver does, step by step.
pub trait Observer<const N: usize> {
    /// An accepted step: its dense output is valid on `[t_from, t_to]` (s). A step cut short by a
    /// terminal event ends at the event.
    fn step(&mut self, _dense: &DenseStep<N>, _t_from: f64, _t_to: f64) {}
    /// A non-terminal event was crossed at `t` (s) with state `y`.
    fn event(&mut self, _index: usize, _t: f64, _y: &[f64; N]) {}
    /// Asked after every accepted step that no terminal event ended: true stops the solve
    /// there ([`Stop::Cancelled`]), so that a caller can answer an interrupt within one long
    /// integration. Never, by default.
    fn cancelled(&mut self) -> bool {
        false
    }
}

/// An observer that ignores everything.
impl<const N: usize> Observer<N> for () {}

const SAFETY: f64 = 0.9;
const FAC_MIN: f64 = 0.2; // the step shrinks by at most 5×
const FAC_MAX: f64 = 10.0; // and grows by at most 10×
const BETA: f64 = 0.04; // PI controller weight (Hairer's default for DOPRI5)

/// The Dormand–Prince 5(4) integrator for `N` components.
#[derive(Debug, Clone)]
pub struct Dopri5<const N: usize> {
    opts: Options<N>,
    t: f64,
    y: [f64; N],
    k1: [f64; N],
    h: f64,
    fac_old: f64,
    last_rejected: bool,
    started: bool,
    dense: DenseStep<N>,
    stats: Stats,
}

impl<const N: usize> Dopri5<N> {
    /// A solver with these options; call [`Dopri5::start`] before stepping.
    pub fn new(opts: Options<N>) -> Result<Self, OdeError> {
        opts.validate()?;
        Ok(Dopri5 {
            h: opts.h_init.unwrap_or(0.0),
            opts,
            t: 0.0,
            y: [0.0; N],
            k1: [0.0; N],
            fac_old: 1e-4,
            last_rejected: false,
            started: false,
            dense: DenseStep::constant(0.0, [0.0; N]),
            stats: Stats::default(),
        })
    }

    /// (Re)starts at time `t` (s) and state `y`: one RHS evaluation (the first stage). The step
    /// size proposed by earlier steps is kept, so restarting after an event costs little.
    pub fn start<S: OdeSystem<N>>(&mut self, sys: &S, t: f64, y: [f64; N]) -> Result<(), OdeError> {
        if !t.is_finite() || y.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::InvalidStart(format!("t = {t}, y = {y:?}")));
        }
        self.t = t;
        self.y = y;
        sys.rhs(t, &self.y, &mut self.k1);
        self.stats.rhs_evals += 1;
        if self.k1.iter().any(|v| !v.is_finite()) {
            return Err(OdeError::NonFinite { t });
        }
        if self.h <= 0.0 {
            self.h = self.initial_step(sys);
        }
        self.fac_old = 1e-4;
        self.last_rejected = false;
        self.started = true;
        self.dense = DenseStep::constant(t, y);
        Ok(())
    }

    /// Current time, s.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn y(&self) -> &[f64; N] {
        &self.y
    }

    /// The step size the controller proposes next, s.
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// Work counters since this solver was made.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Dense output of the last accepted step (unspecified after a [`Dopri5::solve`] error).
    pub fn dense(&self) -> &DenseStep<N> {
        &self.dense
    }

    /// Hairer, Nørsett & Wanner's starting-step heuristic (Solving ODEs I, §II.4).
    fn initial_step<S: OdeSystem<N>>(&mut self, sys: &S) -> f64 {
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..N {
            let sc = self.opts.atol[i] + self.opts.rtol[i] * self.y[i].abs();
            d0 += (self.y[i] / sc).powi(2);
            d1 += (self.k1[i] / sc).powi(2);
        }
        let (d0, d1) = ((d0 / N as f64).sqrt(), (d1 / N as f64).sqrt());
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(self.opts.h_max);
        let mut y1 = [0.0; N];
        for i in 0..N {
            y1[i] = self.y[i] + h0 * self.k1[i];
        }
        let mut f1 = [0.0; N];
        sys.rhs(self.t + h0, &y1, &mut f1);
        self.stats.rhs_evals += 1;
        let mut d2 = 0.0;
        for i in 0..N {
            let sc = self.opts.atol[i] + self.opts.rtol[i] * self.y[i].abs();
            d2 += ((f1[i] - self.k1[i]) / sc).powi(2);
        }
        let d2 = (d2 / N as f64).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(0.2) };
        let h = (100.0 * h0).min(h1).min(self.opts.h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6_f64.min(self.opts.h_max)
        }
    }

    /// Takes one accepted step that does not pass `t_max` (s), retrying with smaller steps as
    /// the error control demands. Counts attempts into `attempts`. The last stage (at the step's
    /// end point) is evaluated by `last_stage`, which may also write the event values there into
    /// `g_end` and then returns true.
    fn step<S, L>(
        &mut self,
        sys: &S,
        last_stage: &mut L,
        g_end: &mut [f64],
        t_max: f64,
        attempts: &mut u64,
    ) -> Result<bool, OdeError>
    where
        S: OdeSystem<N>,
        L: FnMut(f64, &[f64; N], &mut [f64; N], &mut [f64]) -> bool,
    {
        let (t, y, k1) = (self.t, self.y, self.k1);
        // The stages go straight into the dense output (rewritten by a rejected attempt, read
        // only once a step is accepted), so accepting a step copies no stage.
        let mut k2 = [0.0; N];
        let mut ys = [0.0; N];
        loop {
            *attempts += 1;
            if *attempts > self.opts.max_steps {
                return Err(OdeError::TooManySteps { t, max: self.opts.max_steps });
            }
            let mut h = self.h.min(self.opts.h_max);
            let last = t + 1.01 * h >= t_max;
            if last {
                h = t_max - t;
            }
            if h <= 4.0 * f64::EPSILON * t.abs().max(1e-3) {
                return Err(OdeError::StepSizeUnderflow { t, h });
            }
            let d = &mut self.dense;
            for i in 0..N {
                ys[i] = y[i] + h * A21 * k1[i];
            }
            sys.rhs(t + C2 * h, &ys, &mut k2);
            for i in 0..N {
                ys[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
            }
            sys.rhs(t + C3 * h, &ys, &mut d.k3);
            for i in 0..N {
                ys[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * d.k3[i]);
            }
            sys.rhs(t + C4 * h, &ys, &mut d.k4);
            for i in 0..N {
                ys[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * d.k3[i] + A54 * d.k4[i]);
            }
            sys.rhs(t + C5 * h, &ys, &mut d.k5);
            for i in 0..N {
                ys[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * d.k3[i] + A64 * d.k4[i] + A65 * d.k5[i]);
            }
            let t_new = if last { t_max } else { t + h };
            sys.rhs(t_new, &ys, &mut d.k6);
            for i in 0..N {
                d.y1[i] = y[i] + h * (A71 * k1[i] + A73 * d.k3[i] + A74 * d.k4[i] + A75 * d.k5[i] + A76 * d.k6[i]);
            }
            let events_done = last_stage(t_new, &d.y1, &mut d.k7, g_end);
            self.stats.rhs_evals += 6;

            let (k3, k4, k5, k6, k7, y_new) = (&d.k3, &d.k4, &d.k5, &d.k6, &d.k7, &d.y1);
            let mut err = 0.0;
            for i in 0..N {
                let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
                let sc = self.opts.atol[i] + self.opts.rtol[i] * y[i].abs().max(y_new[i].abs());
                err += (e / sc) * (e / sc);
            }
            let err = (err / N as f64).sqrt();
            if !err.is_finite() || k7.iter().any(|v| !v.is_finite()) {
                // A stage left the region where the system is defined: retreat hard.
                self.stats.rejected += 1;
                self.h = h * FAC_MIN;
                self.last_rejected = true;
                continue;
            }
            // PI step-size control (Hairer, Solving ODEs II, §IV.2 / DOPRI5's "beta").
            let fac11 = err.powf(0.2 - BETA * 0.75);
            if err <= 1.0 {
                let fac = (fac11 / self.fac_old.powf(BETA) / SAFETY).clamp(1.0 / FAC_MAX, 1.0 / FAC_MIN);
                let mut h_new = h / fac;
                if self.last_rejected {
                    h_new = h_new.min(h);
                }
                self.fac_old = err.max(1e-4);
                self.last_rejected = false;
                self.stats.accepted += 1;
                self.t = t_new;
                self.y = *y_new;
                self.k1 = *k7;
                (d.t0, d.h, d.y0, d.k1) = (t, h, y, k1);
                // A step shortened to land on t_max says nothing about the size the error allows.
                self.h = if last { h_new.max(self.h) } else { h_new };
                return Ok(events_done);
            }
            self.stats.rejected += 1;
            self.h = h / (fac11 / SAFETY).min(1.0 / FAC_MIN);
            self.last_rejected = true;
        }
    }

    /// Integrates from the current time to `t_end` (s), watching `events` on the dense output
    /// of every accepted step and telling `observer` about each step and non-terminal event.
    /// Stops at `t_end` or at the first terminal event, located to within
    /// [`Options::event_tol`].
    pub fn solve<S, E, O>(&mut self, sys: &S, events: &E, t_end: f64, observer: &mut O) -> Result<Stop<N>, OdeError>
    where
        S: OdeSystem<N>,
        E: EventSet<N> + ?Sized,
        O: Observer<N> + ?Sized,
    {
        let mut last_stage = |t: f64, y: &[f64; N], dydt: &mut [f64; N], _: &mut [f64]| {
            sys.rhs(t, y, dydt);
            false
        };
        self.solve_with(sys, &mut last_stage, events, t_end, observer)
    }

    /// [`Dopri5::solve`] for a system that is its own event set: the same steps, events and
    /// bits, with the events at each step's end read from the step's last stage evaluation
    /// instead of evaluated again.
    pub fn solve_hybrid<H, O>(&mut self, sys: &H, t_end: f64, observer: &mut O) -> Result<Stop<N>, OdeError>
    where
        H: HybridSystem<N>,
        O: Observer<N> + ?Sized,
    {
        let mut last_stage = |t: f64, y: &[f64; N], dydt: &mut [f64; N], g: &mut [f64]| {
            sys.rhs_and_events(t, y, dydt, g);
            true
        };
        self.solve_with(sys, &mut last_stage, sys, t_end, observer)
    }

    fn solve_with<S, L, E, O>(
        &mut self,
        sys: &S,
        last_stage: &mut L,
        events: &E,
        t_end: f64,
        observer: &mut O,
    ) -> Result<Stop<N>, OdeError>
    where
        S: OdeSystem<N>,
        L: FnMut(f64, &[f64; N], &mut [f64; N], &mut [f64]) -> bool,
        E: EventSet<N> + ?Sized,
        O: Observer<N> + ?Sized,
    {
        if !self.started {
            return Err(OdeError::InvalidStart("solve called before start".into()));
        }
        if !(t_end.is_finite() && t_end >= self.t) {
            return Err(OdeError::InvalidStart(format!("t_end = {t_end} is before t = {}", self.t)));
        }
        let n_ev = events.len();
        if n_ev > MAX_EVENTS {
            return Err(OdeError::InvalidStart(format!("{n_ev} events; at most {MAX_EVENTS}")));
        }
        let mut g_old = [0.0; MAX_EVENTS];
        let mut g_new = [0.0; MAX_EVENTS];
        events.eval(self.t, &self.y, &mut g_old[..n_ev]);
        let mut attempts = 0;
        while self.t < t_end {
            let t_from = self.t;
            let events_done = self.step(sys, last_stage, &mut g_new[..n_ev], t_end, &mut attempts)?;
            if self.y.iter().any(|v| !v.is_finite()) {
                return Err(OdeError::NonFinite { t: self.t });
            }
            if !events_done {
                events.eval(self.t, &self.y, &mut g_new[..n_ev]);
            }
            match events::first_crossings(
                events,
                &self.dense,
                t_from,
                self.t,
                &g_old[..n_ev],
                &g_new[..n_ev],
                self.opts.event_tol,
            ) {
                None => {
                    observer.step(&self.dense, t_from, self.t);
                    g_old[..n_ev].copy_from_slice(&g_new[..n_ev]);
                }
                Some(found) => {
                    let stop_at = found.terminal.map(|(_, t)| t).unwrap_or(self.t);
                    for &(index, t) in found.passing.iter().take(found.n_passing) {
                        if t <= stop_at {
                            observer.event(index, t, &self.dense.eval(t));
                        }
                    }
                    match found.terminal {
                        Some((index, t)) => {
                            let y = self.dense.eval(t);
                            observer.step(&self.dense, t_from, t);
                            self.t = t;
                            self.y = y;
                            self.started = false;
                            return Ok(Stop::Event { index, t, y });
                        }
                        None => {
                            observer.step(&self.dense, t_from, self.t);
                            g_old[..n_ev].copy_from_slice(&g_new[..n_ev]);
                        }
                    }
                }
            }
            if self.t < t_end && observer.cancelled() {
                return Ok(Stop::Cancelled { t: self.t });
            }
        }
        Ok(Stop::Reached)
    }
}

#[cfg(test)]
mod tests;
