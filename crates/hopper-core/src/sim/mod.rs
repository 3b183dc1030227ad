//! The hybrid simulator (MODEL.md §4–5): flight, slide and stick stretches integrated by
//! [`crate::ode::Dopri5`], stopped exactly at every event, with the failure rules.

mod episode;
mod guard;
mod segment;

pub use episode::{Episode, REANCHOR_CONTACT_M};

use serde::{Deserialize, Serialize};

use crate::dynamics::{Contact, Model, SlideDir, DIM};
use crate::error::{check, CoreError};
use crate::ode::{DenseStep, Observer, Options};
use crate::params::RobotParams;
use crate::terrain::Terrain;

/// Why an episode ended early (MODEL.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// The knee point went below the ground under it (a second contact point).
    KneeTouch,
    /// The hip or an end of the body bar went below the ground under it.
    BodyTouch,
    /// The knee flexed past `knee.fail_min_deg`.
    KneeFlexLimit,
    /// The knee extended past `knee.fail_max_deg`.
    KneeExtLimit,
    /// The foot struck the riser of an up-step.
    Tripped,
}

impl Failure {
    /// The name used in JSON and messages.
    pub fn name(self) -> &'static str {
        match self {
            Failure::KneeTouch => "knee_touch",
            Failure::BodyTouch => "body_touch",
            Failure::KneeFlexLimit => "knee_flex_limit",
            Failure::KneeExtLimit => "knee_ext_limit",
            Failure::Tripped => "tripped",
        }
    }
}

/// How a run ended: every cycle it was given, or the failure that stopped it. JSON and messages
/// write it as its [`Status::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// No failure: every cycle ran (or the run stopped at the first apex).
    Completed,
    /// A failure ended the run.
    Failed(Failure),
}

impl Status {
    /// `completed`, or the failure's name ([`Failure::name`]).
    pub fn name(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Failed(f) => f.name(),
        }
    }
}

impl From<Option<Failure>> for Status {
    fn from(failure: Option<Failure>) -> Self {
        failure.map_or(Status::Completed, Status::Failed)
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Status {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Status {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        named_or_failure(d, &[("completed", Status::Completed)], Status::Failed)
    }
}

/// Reads a name that is one of `named` or else a failure's, wrapped by `failed`: the JSON form
/// of the enums that add outcomes of their own to [`Failure`] ([`Status`],
/// [`crate::analysis::ReturnOutcome`]).
pub(crate) fn named_or_failure<'de, D: serde::Deserializer<'de>, T: Copy>(
    d: D,
    named: &[(&str, T)],
    failed: fn(Failure) -> T,
) -> Result<T, D::Error> {
    use serde::de::{value::StrDeserializer, Error, IntoDeserializer};
    let name = String::deserialize(d)?;
    if let Some(&(_, v)) = named.iter().find(|(n, _)| *n == name) {
        return Ok(v);
    }
    let others: Vec<String> = named.iter().map(|(n, _)| format!("`{n}`")).collect();
    let as_failure: StrDeserializer<'_, D::Error> = name.as_str().into_deserializer();
    Failure::deserialize(as_failure)
        .map(failed)
        .map_err(|e| D::Error::custom(format_args!("{e}, or {}", others.join(", "))))
}

/// What happened at an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The foot touched the ground (flight → slide).
    Touchdown,
    /// The foot left the ground.
    Liftoff,
    /// A sliding foot stopped and static friction holds it.
    Stick,
    /// A sticking foot broke free.
    Slip,
    /// A sliding foot stopped and slides back the other way.
    SlideReverse,
    /// Highest point of a flight after a lift-off (body ẏ = 0).
    Apex,
    /// A motor cycle ended.
    CycleEnd,
    /// The foot crossed a terrain edge.
    TerrainEdge,
    /// A failure ended the episode.
    Failure(Failure),
}

/// One located event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    /// Time, s.
    pub t: f64,
    /// What happened.
    pub kind: EventKind,
    /// State `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` at that time (m, rad, m/s, rad/s).
    pub state: [f64; DIM],
}

/// One motor cycle (leg step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CycleRecord {
    /// 1-based cycle number.
    pub index: usize,
    /// Oscillation frequency ω, Hz.
    pub omega_hz: f64,
    /// Start and end time, s (the end is the failure time for a failed cycle).
    pub t_start: f64,
    /// See `t_start`.
    pub t_end: f64,
    /// First touchdown in the cycle, s.
    pub touchdown_s: Option<f64>,
    /// First lift-off after that touchdown, s.
    pub liftoff_s: Option<f64>,
    /// Foot height above the ground at the first apex after a lift-off in the cycle, m.
    pub apex_height_m: Option<f64>,
    /// Gait of the first touchdown: 1 if the hip then swings the foot backward, 2 if forward.
    pub gait: Option<u8>,
    /// Hip x at the end of the cycle, m.
    pub x_end: f64,
    /// Whether the cycle ended without failure.
    pub completed: bool,
    /// The failure that ended it, if any.
    pub failure: Option<Failure>,
}

/// How the whole run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// `completed`, or the failure that ended the run.
    pub status: Status,
    /// Hip x at the end minus at the start, m (negative when it hopped backward).
    pub distance: f64,
    /// Cycles that ended without failure.
    pub cycles_completed: usize,
    /// Simulated time, s.
    pub duration: f64,
    /// distance / duration, m/s.
    pub speed: f64,
}

/// Trajectory samples at a fixed rate, interpolated from the dense output.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trajectory {
    /// Time, s.
    pub t: Vec<f64>,
    /// Hip position, m.
    pub x: Vec<f64>,
    /// See `x`.
    pub y: Vec<f64>,
    /// Hip angle θ1 and knee angle θ2, rad.
    pub theta1: Vec<f64>,
    /// See `theta1`.
    pub theta2: Vec<f64>,
    /// Hip velocity, m/s.
    pub xdot: Vec<f64>,
    /// See `xdot`.
    pub ydot: Vec<f64>,
    /// Joint rates, rad/s.
    pub theta1dot: Vec<f64>,
    /// See `theta1dot`.
    pub theta2dot: Vec<f64>,
    /// Foot position, m.
    pub foot_x: Vec<f64>,
    /// See `foot_x`.
    pub foot_y: Vec<f64>,
    /// Contact state: 0 flight, 1 slide forward, 2 slide backward, 3 stick.
    pub mode: Vec<u8>,
}

/// Work done by the integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Counters {
    /// RHS evaluations.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps.
    pub rejected: u64,
    /// Smooth stretches integrated (one more than the events that restarted the integrator).
    pub segments: u64,
}

/// Everything a simulation returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimResult {
    /// Located events in time order (empty unless [`SimOptions::record_events`]).
    pub events: Vec<EventRecord>,
    /// One record per motor cycle begun.
    pub cycles: Vec<CycleRecord>,
    /// How it ended.
    pub outcome: Outcome,
    /// Integrator work.
    pub counters: Counters,
    /// Samples, if a rate was requested.
    pub trajectory: Option<Trajectory>,
    /// State at the end.
    pub final_state: [f64; DIM],
}

/// The start state (MODEL.md §5): an apex at t = 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Start {
    /// Foot clearance above the ground at the start, m (default 0.03).
    pub y0: f64,
    /// Horizontal speed at the start, m/s (default 0).
    pub xdot0: f64,
}

impl Default for Start {
    fn default() -> Self {
        Start { y0: 0.03, xdot0: 0.0 }
    }
}

impl Start {
    /// Checks the clearance (in (0, 1] m) and the speed (within ±10 m/s); the error names
    /// `y0` or `xdot0`.
    pub fn validate(&self) -> Result<(), CoreError> {
        check(
            "y0",
            self.y0,
            self.y0 > 0.0 && self.y0 <= 1.0,
            "must be in (0, 1] m (the foot starts above the ground)",
        )?;
        check("xdot0", self.xdot0, self.xdot0.abs() <= 10.0, "must be within ±10 m/s")
    }
}

/// Where a run stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Until {
    /// After every cycle of the policy (or a failure).
    #[default]
    AllCycles,
    /// At the first apex after the first lift-off (one step of the return map), keeping the
    /// last frequency if the policy runs out first.
    FirstApex,
}

/// What to record.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimOptions {
    /// Trajectory sample rate, Hz; `None` for no trajectory.
    pub sample_rate_hz: Option<f64>,
    /// Whether to keep the event list.
    pub record_events: bool,
    /// Where to stop.
    pub until: Until,
}

impl SimOptions {
    /// Checks the sample rate (in (0, 1e5] Hz) and that the records of `omegas` (Hz), with the
    /// trajectory at that rate, fit in memory ([`crate::limits`]).
    pub fn validate(&self, omegas: &[f64]) -> Result<(), CoreError> {
        use crate::limits::{check_memory, CYCLE_BYTES, CYCLE_EVENTS_BYTES};
        let per_cycle = CYCLE_BYTES + if self.record_events { CYCLE_EVENTS_BYTES } else { 0.0 };
        check_memory("simulation", omegas.len() as f64, "motor cycles", per_cycle)?;
        let seconds: f64 = omegas.iter().map(|w| 1.0 / w).sum();
        crate::limits::check_episode_time("simulation", seconds, &format!("{} cycles", omegas.len()))?;
        let Some(r) = self.sample_rate_hz else { return Ok(()) };
        check("sample_rate", r, r > 0.0 && r <= 1e5, "must be in (0, 1e5] Hz")?;
        // The longest run: every cycle, and for the return map one more at the last frequency.
        let mut duration: f64 = omegas.iter().map(|w| 1.0 / w).sum();
        if self.until == Until::FirstApex {
            duration += omegas.last().map_or(0.0, |w| 1.0 / w);
        }
        crate::limits::check_memory("trajectory", (duration * r).ceil() + 1.0, "samples", crate::limits::SAMPLE_BYTES)
    }
}

/// A robot ready to simulate: validated parameters and their compiled model.
#[derive(Debug, Clone)]
pub struct Robot {
    params: RobotParams,
    model: Model,
    options: Options<DIM>,
}

impl Robot {
    /// Validates `params` and compiles them.
    pub fn new(params: RobotParams) -> Result<Self, CoreError> {
        let params = params.resolved()?;
        let model = Model::new(&params);
        let s = &params.solver;
        let options = Options::uniform(s.rtol, s.atol, s.max_step);
        Ok(Robot { params, model, options })
    }

    /// The parameters, with every optional value filled in.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// The compiled model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The start state of MODEL.md §5 for a first cycle at `omega_hz` (Hz) over `terrain`.
    pub fn start_state(&self, terrain: &Terrain, start: &Start, omega_hz: f64) -> [f64; DIM] {
        let m = &self.model;
        // The hip starts at the offset B with the servo target's rate at the cycle start (eq. 5 at
        // t − t_k = 0), so the PD torque does not jerk at t = 0.
        let (_, thd_dot) = crate::hip::target(m.offset, m.amplitude, m.phase, omega_hz, 0.0);
        [0.0, terrain.height(0.0) + m.l_nom + start.y0, m.offset, m.rest, start.xdot0, 0.0, thd_dot, 0.0]
    }
}

/// Checks a policy: at least one frequency, each finite and within (0, 100] Hz.
pub fn check_policy(omegas: &[f64]) -> Result<(), CoreError> {
    if omegas.is_empty() {
        return Err(CoreError::invalid("omegas", "[]", "a policy needs at least one frequency"));
    }
    for (i, &w) in omegas.iter().enumerate() {
        check(&format!("omega[{}]", i + 1), w, w > 0.0 && w <= 100.0, "must be in (0, 100] Hz")?;
    }
    Ok(())
}

/// Accepted integrator steps between two looks at an episode's cancel check: a few
/// milliseconds of integration on one core.
pub const CANCEL_POLL_STEPS: u32 = 256;

/// Follows the run for the observer: trajectory samples, apexes, the current contact state,
/// and the caller's cancel check, asked every [`CANCEL_POLL_STEPS`] accepted steps.
struct Recorder<'a> {
    model: &'a Model,
    cancelled: &'a dyn Fn() -> bool,
    /// Accepted steps since the cancel check was last asked.
    since_poll: u32,
    contact: Contact,
    rate: Option<f64>,
    next_sample: u64,
    traj: Trajectory,
    apexes: Vec<(f64, [f64; DIM])>,
    watch_apex: bool,
}

impl Recorder<'_> {
    fn sample(&mut self, t: f64, y: &[f64; DIM]) {
        let (_, foot) = self.model.knee_and_foot(y);
        let tr = &mut self.traj;
        tr.t.push(t);
        tr.x.push(y[0]);
        tr.y.push(y[1]);
        tr.theta1.push(y[2]);
        tr.theta2.push(y[3]);
        tr.xdot.push(y[4]);
        tr.ydot.push(y[5]);
        tr.theta1dot.push(y[6]);
        tr.theta2dot.push(y[7]);
        tr.foot_x.push(foot[0]);
        tr.foot_y.push(foot[1]);
        tr.mode.push(match self.contact {
            Contact::Flight => 0,
            Contact::Slide(SlideDir::Forward) => 1,
            Contact::Slide(SlideDir::Backward) => 2,
            Contact::Stick => 3,
        });
    }
}

impl Observer<DIM> for Recorder<'_> {
    fn step(&mut self, dense: &DenseStep<DIM>, _t_from: f64, t_to: f64) {
        let Some(rate) = self.rate else { return };
        loop {
            let t = self.next_sample as f64 / rate;
            // Cycle ends are sums of 1/ω and may fall an ulp short of a sample time.
            if t > t_to + 1e-12 * t_to.max(1.0) {
                break;
            }
            self.sample(t, &dense.eval(t));
            self.next_sample += 1;
        }
    }

    fn event(&mut self, _index: usize, t: f64, y: &[f64; DIM]) {
        // The only non-terminal guard is the apex (`guard::apexes`).
        // Every apex of a flight that began with a lift-off (not the start state, which is one
        // by construction); a leg swing can lift the body into a second apex in one flight.
        if self.watch_apex {
            self.apexes.push((t, *y));
        }
    }

    fn cancelled(&mut self) -> bool {
        self.since_poll += 1;
        if self.since_poll < CANCEL_POLL_STEPS {
            return false;
        }
        self.since_poll = 0;
        (self.cancelled)()
    }
}

/// The slide a sticking foot breaks into: static friction λ > 0 was holding it against sliding
/// toward −x, so it slides that way.
fn slip_contact(e: &crate::dynamics::Eval) -> Contact {
    Contact::Slide(if e.gx > 0.0 { SlideDir::Backward } else { SlideDir::Forward })
}

/// Most restarts allowed at one instant before the run is declared chattering.
const MAX_RESTARTS_AT_ONE_TIME: u32 = 64;

/// Simulates `omegas` (Hz, one per motor cycle) from `start` over `terrain`: an [`Episode`]
/// advanced through the frequencies in turn.
pub fn simulate(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    omegas: &[f64],
    opts: &SimOptions,
) -> Result<SimResult, CoreError> {
    let result = simulate_cancellable(robot, terrain, start, omegas, opts, &|| false)?;
    Ok(result.expect("a run that is never cancelled runs to its end"))
}

/// [`simulate`], asking `cancelled` before every motor cycle and within each one (every
/// [`CANCEL_POLL_STEPS`] integrator steps), and returning `Ok(None)` as soon as it says true:
/// for callers that must answer an interrupt.
pub fn simulate_cancellable(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    omegas: &[f64],
    opts: &SimOptions,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<SimResult>, CoreError> {
    check_policy(omegas)?;
    opts.validate(omegas)?;
    let mut episode = Episode::new(robot, terrain, *start, *opts)?;
    let n = omegas.len();
    for k in 0.. {
        if cancelled() {
            return Ok(None);
        }
        if episode.advance_cancellable(omegas[k.min(n - 1)], cancelled)?.is_none() {
            return Ok(None);
        }
        let done = k + 1;
        // The return map allows one extra cycle at the last frequency while no apex has come.
        if episode.is_over() || (done >= n && opts.until == Until::AllCycles) || done > n {
            break;
        }
    }
    Ok(Some(episode.finish()))
}

#[cfg(test)]
mod delay_tests;
#[cfg(test)]
mod tests;
