//! An episode advanced one motor cycle at a time, its frequency chosen as it goes.
//!
//! [`super::simulate`] is this stepper driven over a fixed list of frequencies, so a run stepped
//! cycle by cycle (a Gymnasium environment, a feedback policy) gives bit-identical results to
//! the same frequencies given at once. The integrator restarts at every cycle boundary anyway
//! (the drive changes there), and it keeps its proposed step size across restarts; the stepper
//! keeps the solver between calls, so nothing differs.

use std::borrow::Borrow;
use std::collections::VecDeque;

use crate::dynamics::{regime_of, Contact, Drive, Regime, SlideDir, DIM};
use crate::error::{check, CoreError};
use crate::ode::{Dopri5, Stop};
use crate::terrain::Terrain;

use super::guard::Reaction;
use super::segment::Segment;
use super::{
    slip_contact, Counters, CycleRecord, EventKind, EventRecord, Failure, Outcome, Recorder, Robot, SimOptions,
    SimResult, Start, Trajectory, Until, MAX_RESTARTS_AT_ONE_TIME,
};

/// How far an observed foot may contradict the model's contact before
/// [`Episode::set_state`] follows the observation, m.
pub const REANCHOR_CONTACT_M: f64 = 0.005;

/// How slowly a foot on the ground may move for [`Episode::resume`] to take it as stuck, m/s.
pub const STUCK_FOOT_MPS: f64 = 1e-6;

/// One episode in progress over a robot and a terrain it holds (`&Robot` and `&Terrain`, or
/// owned or shared ones such as `Arc<Robot>`).
///
/// [`Episode::advance`] runs the next motor cycle at the frequency given; it returns once the
/// cycle ends, a failure ends the episode, or (with [`Until::FirstApex`]) the first apex after a
/// lift-off is reached. An episode has no length of its own: the caller decides when to stop.
#[derive(Debug, Clone)]
pub struct Episode<R: Borrow<Robot>, T: Borrow<Terrain>> {
    robot: R,
    terrain: T,
    st: State,
}

/// Everything the simulation loop carries from one cycle to the next.
#[derive(Debug, Clone)]
struct State {
    start: Start,
    opts: SimOptions,
    solver: Dopri5<DIM>,
    /// Whether the first cycle has begun.
    begun: bool,
    /// An error or a terminal event ended the episode.
    over: bool,
    t: f64,
    /// Time before the last integration, s: a restart at the same time counts toward chatter.
    t_prev: f64,
    y: [f64; DIM],
    x0: f64,
    // The segment's state (its model and terrain are borrowed afresh on each call).
    contact: Contact,
    regime: Regime,
    drive: Drive,
    level: usize,
    ground: f64,
    // The recorder's state.
    next_sample: u64,
    traj: Trajectory,
    apexes: Vec<(f64, [f64; DIM])>,
    watch_apex: bool,
    events: Vec<EventRecord>,
    cycles: Vec<CycleRecord>,
    /// Cycles finished (the 0-based index of the next one).
    k: usize,
    t_cycle_end: f64,
    /// Cycles the servo has not begun to follow yet (it lags by `Model::delay`): when it
    /// switches, s, and the drive it switches to.
    servo_behind: VecDeque<(f64, Drive)>,
    segments: u64,
    restarts_here: u32,
    failure: Option<Failure>,
    stopped_at_apex: bool,
}

impl<R: Borrow<Robot>, T: Borrow<Terrain>> Episode<R, T> {
    /// An episode that will start from `start` (MODEL.md §5) when the first cycle's frequency is
    /// given. Checks `y0` ∈ (0, 1] m, `|ẋ0|` ≤ 10 m/s and the sample rate ∈ (0, 1e5] Hz.
    pub fn new(robot: R, terrain: T, start: Start, opts: SimOptions) -> Result<Self, CoreError> {
        start.validate()?;
        if let Some(r) = opts.sample_rate_hz {
            check("sample_rate", r, r > 0.0 && r <= 1e5, "must be in (0, 1e5] Hz")?;
        }
        let solver = Dopri5::new(robot.borrow().options.clone())?;
        // Before the first cycle: the start pose with the hip at rest (its rate is the one the
        // first frequency commands, MODEL.md §5, set when that frequency is given).
        let y = robot.borrow().start_state(terrain.borrow(), &start, 0.0);
        let st = State {
            start,
            opts,
            solver,
            begun: false,
            over: false,
            t: 0.0,
            t_prev: 0.0,
            y,
            x0: y[0],
            contact: Contact::Flight,
            regime: Regime::default(),
            drive: Drive { omega_hz: 0.0, t_start: 0.0 },
            level: 0,
            ground: 0.0,
            next_sample: 0,
            traj: Trajectory::default(),
            apexes: vec![],
            watch_apex: false,
            events: vec![],
            cycles: vec![],
            k: 0,
            t_cycle_end: 0.0,
            servo_behind: VecDeque::new(),
            segments: 0,
            restarts_here: 0,
            failure: None,
            stopped_at_apex: false,
        };
        Ok(Episode { robot, terrain, st })
    }

    /// Runs the next motor cycle at `omega_hz` (Hz, in (0, 100]) and returns its record. Refused
    /// once the episode is over ([`Episode::is_over`]); after an error the episode is over too.
    pub fn advance(&mut self, omega_hz: f64) -> Result<&CycleRecord, CoreError> {
        let record = self.advance_cancellable(omega_hz, &|| false)?;
        Ok(record.expect("a cycle that is never cancelled runs to its end"))
    }

    /// [`Episode::advance`], asking `cancelled` every [`super::CANCEL_POLL_STEPS`] integrator
    /// steps within the cycle and returning `Ok(None)` as soon as it says true: for callers
    /// that must answer an interrupt even within one long cycle. A cancelled cycle cannot go
    /// on, so the episode is over then.
    pub fn advance_cancellable(
        &mut self,
        omega_hz: f64,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Option<&CycleRecord>, CoreError> {
        check("omega", omega_hz, omega_hz > 0.0 && omega_hz <= 100.0, "must be in (0, 100] Hz")?;
        let end = self.time() + 1.0 / omega_hz;
        crate::limits::check_episode_time(
            "episode",
            end,
            &format!("a cycle at {} Hz from t = {:.3} s", crate::error::num(omega_hz), self.time()),
        )?;
        if self.st.over {
            return Err(CoreError::invalid(
                "episode",
                self.outcome().status,
                "is over (a failure, the first apex, a cancel or an error ended it); start a new one",
            ));
        }
        let (robot, terrain) = (self.robot.borrow(), self.terrain.borrow());
        let result = self.st.run_cycle(robot, terrain, omega_hz, cancelled);
        if !matches!(result, Ok(true)) {
            self.st.over = true;
        }
        if !result? {
            return Ok(None);
        }
        Ok(Some(self.st.cycles.last().expect("a cycle was begun")))
    }

    /// An episode between two cycles at state `y` (`[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`), as a
    /// model built from a state a robot observed mid-run: time 0, distance measured from `y`'s
    /// x, in flight unless the foot is below or within [`REANCHOR_CONTACT_M`] above the ground (then stuck
    /// if it moves slower than `STUCK_FOOT_MPS` (1e-6 m/s) and static friction holds it, else sliding
    /// the way it moves). A servo that lags (`hip.delay_s`) holds the target at the cycle's
    /// start for its delay, since the command before it is not part of the state.
    pub fn resume(robot: R, terrain: T, y: [f64; DIM], opts: SimOptions) -> Result<Self, CoreError> {
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::invalid(&format!("state[{i}]"), y[i], "must be finite"));
        }
        let mut ep = Episode::new(robot, terrain, Start::default(), opts)?;
        let (m, terrain) = (&ep.robot.borrow().model, ep.terrain.borrow());
        let (_, foot) = m.knee_and_foot(&y);
        let level = terrain.segment(foot[0]);
        let mut seg = Segment {
            model: m,
            terrain,
            contact: Contact::Flight,
            regime: Regime::default(),
            drive: Drive { omega_hz: 0.0, t_start: 0.0 },
            level,
            ground: terrain.level(level),
            apex_terminal: false,
        };
        // The ground is compliant (eq. 3): a foot in stance lies below its level.
        if foot[1] - seg.ground <= REANCHOR_CONTACT_M {
            let vx = seg.eval(0.0, &y).foot_vel[0];
            // A foot at rest on the ground that static friction can hold sticks (eq. 4), as a
            // sliding foot that stops would.
            let stuck = Segment { contact: Contact::Stick, ..seg }.eval(0.0, &y);
            seg.contact = if vx.abs() <= STUCK_FOOT_MPS && stuck.gy > 0.0 && stuck.gx.abs() <= m.mu_stick * stuck.gy {
                Contact::Stick
            } else {
                Contact::Slide(SlideDir::of(vx))
            };
        }
        let regime = regime_of(&seg.eval(0.0, &y), m);
        let st = &mut ep.st;
        (st.begun, st.y, st.x0) = (true, y, y[0]);
        (st.contact, st.regime, st.drive, st.level, st.ground) = (seg.contact, regime, seg.drive, level, seg.ground);
        Ok(ep)
    }

    /// Tells an episode just resumed ([`Episode::resume`]) the frequency of the cycle that
    /// ended at its state, Hz: a servo that lags (`hip.delay_s`) then tracks that cycle's target
    /// for its delay, as the robot's did, instead of holding the target at the cycle's start.
    /// Refused once a cycle has run, or for a frequency outside (0, 100] Hz.
    pub fn set_previous_cycle(&mut self, omega_hz: f64) -> Result<(), CoreError> {
        check("omega", omega_hz, omega_hz > 0.0 && omega_hz <= 100.0, "must be in (0, 100] Hz")?;
        if !self.st.begun || !self.st.cycles.is_empty() {
            return Err(CoreError::invalid(
                "episode",
                self.outcome().status,
                "takes the previous cycle only when resumed",
            ));
        }
        let st = &mut self.st;
        st.drive = Drive { omega_hz, t_start: st.t - 1.0 / omega_hz };
        Ok(())
    }

    /// Moves the episode to state `y` (`[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`, m, rad, m/s, rad/s)
    /// between two cycles: a model re-anchored to what a robot observed. The contact follows the
    /// observation where it contradicts the model by more than [`REANCHOR_CONTACT_M`]: a foot
    /// that far above the ground is in flight, a foot in flight that far below it touches down
    /// (sliding the way it moves); otherwise the model's contact stands. Refused before the first
    /// cycle (the start sets the state), once the episode is over, and for a non-finite state.
    pub fn set_state(&mut self, y: [f64; DIM]) -> Result<(), CoreError> {
        if !self.st.begun || self.st.over {
            return Err(CoreError::invalid("episode", self.outcome().status, "takes a state only between two cycles"));
        }
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::invalid(&format!("state[{i}]"), y[i], "must be finite"));
        }
        let (robot, terrain) = (self.robot.borrow(), self.terrain.borrow());
        let m = &robot.model;
        let (_, foot) = m.knee_and_foot(&y);
        let level = terrain.segment(foot[0]);
        let clearance = foot[1] - terrain.level(level);
        let st = &mut self.st;
        let mut seg = Segment {
            model: m,
            terrain,
            contact: st.contact,
            regime: st.regime,
            drive: st.drive,
            level,
            ground: terrain.level(level),
            apex_terminal: false,
        };
        if st.contact != Contact::Flight && clearance > REANCHOR_CONTACT_M {
            seg.contact = Contact::Flight;
        } else if st.contact == Contact::Flight && clearance < -REANCHOR_CONTACT_M {
            seg.contact = Contact::Slide(SlideDir::of(seg.eval(st.t, &y).foot_vel[0]));
        }
        st.y = y;
        st.contact = seg.contact;
        st.level = level;
        st.ground = seg.ground;
        st.regime = regime_of(&seg.eval(st.t, &y), m);
        Ok(())
    }

    /// Replaces the terrain between two cycles (a model whose view of the ground grew); the
    /// level under the foot follows at the next [`Episode::set_state`], which must come before
    /// the next cycle.
    pub fn replace_terrain(&mut self, terrain: T) {
        self.terrain = terrain;
    }

    /// Whether a failure, a terminal apex or an error ended the episode.
    pub fn is_over(&self) -> bool {
        self.st.over
    }

    /// The failure that ended the episode, if any.
    pub fn failure(&self) -> Option<Failure> {
        self.st.failure
    }

    /// State `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` now (m, rad, m/s, rad/s). Before the first cycle:
    /// the start state with θ̇1 = 0, since the first frequency sets the hip's start rate.
    pub fn state(&self) -> &[f64; DIM] {
        &self.st.y
    }

    /// Time now, s.
    pub fn time(&self) -> f64 {
        self.st.t
    }

    /// Hip x now minus at the start, m.
    pub fn distance(&self) -> f64 {
        self.st.y[0] - self.st.x0
    }

    /// One record per cycle begun.
    pub fn cycles(&self) -> &[CycleRecord] {
        &self.st.cycles
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        self.robot.borrow()
    }

    /// The terrain.
    pub fn terrain(&self) -> &Terrain {
        self.terrain.borrow()
    }

    /// The terrain as given to [`Episode::new`] (a reference, `Arc` or value).
    pub fn terrain_source(&self) -> &T {
        &self.terrain
    }

    /// Integrator work so far.
    pub fn counters(&self) -> Counters {
        let stats = self.st.solver.stats();
        Counters {
            rhs_evals: stats.rhs_evals,
            accepted: stats.accepted,
            rejected: stats.rejected,
            segments: self.st.segments,
        }
    }

    /// How the episode stands: `completed` unless a failure ended it.
    pub fn outcome(&self) -> Outcome {
        let st = &self.st;
        let distance = st.y[0] - st.x0;
        let t = st.t;
        Outcome {
            status: st.failure.into(),
            distance,
            cycles_completed: st.cycles.iter().filter(|c| c.completed).count(),
            duration: t,
            speed: if t > 0.0 { distance / t } else { 0.0 },
        }
    }

    /// Everything recorded, as [`super::simulate`] returns it.
    pub fn finish(mut self) -> SimResult {
        let outcome = self.outcome();
        let counters = self.counters();
        let st = &mut self.st;
        SimResult {
            events: std::mem::take(&mut st.events),
            cycles: std::mem::take(&mut st.cycles),
            outcome,
            counters,
            trajectory: st.opts.sample_rate_hz.map(|_| std::mem::take(&mut st.traj)),
            final_state: st.y,
        }
    }
}

impl State {
    fn push_event(&mut self, t: f64, kind: EventKind, y: &[f64; DIM]) {
        if self.opts.record_events {
            self.events.push(EventRecord { t, kind, state: *y });
        }
    }

    fn open_cycle(&mut self) -> &mut CycleRecord {
        self.cycles.last_mut().expect("a cycle is always open")
    }

    /// Begins cycle `k` at `w` Hz and integrates until it ends or the episode does (true), or
    /// until `cancelled` says true (false).
    fn run_cycle(
        &mut self,
        robot: &Robot,
        terrain: &Terrain,
        w: f64,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<bool, CoreError> {
        let m = &robot.model;
        let mut seg = Segment {
            model: m,
            terrain,
            contact: self.contact,
            regime: self.regime,
            drive: self.drive,
            level: self.level,
            ground: self.ground,
            apex_terminal: self.opts.until == Until::FirstApex,
        };
        let mut rec = Recorder {
            model: m,
            cancelled,
            since_poll: 0,
            contact: self.contact,
            rate: self.opts.sample_rate_hz,
            next_sample: self.next_sample,
            traj: std::mem::take(&mut self.traj),
            apexes: std::mem::take(&mut self.apexes),
            watch_apex: self.watch_apex,
        };
        let result = self.integrate_cycle(robot, &mut seg, &mut rec, w);
        self.contact = seg.contact;
        self.regime = seg.regime;
        self.drive = seg.drive;
        self.level = seg.level;
        self.ground = seg.ground;
        self.next_sample = rec.next_sample;
        self.traj = rec.traj;
        self.apexes = rec.apexes;
        self.watch_apex = rec.watch_apex;
        result
    }

    fn new_cycle(&mut self, w: f64) {
        let t = self.t;
        self.cycles.push(CycleRecord {
            index: self.k + 1,
            omega_hz: w,
            t_start: t,
            t_end: t,
            touchdown_s: None,
            liftoff_s: None,
            apex_height_m: None,
            gait: None,
            x_end: 0.0,
            completed: false,
            failure: None,
        });
    }

    /// The episode's step: one motor cycle, integrated stretch by stretch, each stretch ended
    /// by the servo switching to the cycle (when it lags), the cycle's end, or a guard. False
    /// if the recorder's cancel check stopped it first.
    fn integrate_cycle(
        &mut self,
        robot: &Robot,
        seg: &mut Segment<'_>,
        rec: &mut Recorder<'_>,
        w: f64,
    ) -> Result<bool, CoreError> {
        if self.begun {
            self.begin_next_cycle(seg, w)?;
        } else {
            self.begin_first_cycle(robot, seg, rec, w)?;
        }
        loop {
            self.segments += 1;
            rec.contact = seg.contact;
            let t_stop = self.servo_behind.front().map_or(self.t_cycle_end, |&(at, _)| at.min(self.t_cycle_end));
            let stop = self.solver.solve_hybrid(&*seg, t_stop, rec)?;
            self.record_passing_apexes(seg, rec);
            self.t_prev = self.t;
            match stop {
                Stop::Reached if t_stop < self.t_cycle_end => self.servo_follows_next_cycle(seg),
                Stop::Reached => {
                    self.complete_cycle();
                    return Ok(true);
                }
                Stop::Event { index, t, y } => {
                    (self.t, self.y) = (t, y);
                    if self.handle_event(seg, rec, seg.guard(index).reaction) {
                        self.over = true;
                        return Ok(true);
                    }
                }
                Stop::Cancelled { t } => {
                    (self.t, self.y) = (t, *self.solver.y());
                    return Ok(false);
                }
            }
            self.restart(seg)?;
        }
    }

    /// The start state of MODEL.md §5, whose hip rate the first frequency `w` (Hz) sets.
    fn begin_first_cycle(
        &mut self,
        robot: &Robot,
        seg: &mut Segment<'_>,
        rec: &mut Recorder<'_>,
        w: f64,
    ) -> Result<(), CoreError> {
        let (m, terrain) = (seg.model, seg.terrain);
        self.begun = true;
        self.y = robot.start_state(terrain, &self.start, w);
        self.x0 = self.y[0];
        self.t = 0.0;
        seg.contact = Contact::Flight;
        seg.drive = Drive { omega_hz: w, t_start: 0.0 };
        let (_, foot) = m.knee_and_foot(&self.y);
        seg.set_level(terrain.segment(foot[0]));
        seg.regime = regime_of(&seg.eval(self.t, &self.y), m);
        rec.contact = Contact::Flight;
        if self.opts.sample_rate_hz.is_some() {
            rec.sample(0.0, &self.y);
            rec.next_sample = 1;
        }
        self.new_cycle(w);
        self.t_cycle_end = 1.0 / w;
        self.solver.start(&*seg, self.t, self.y)?;
        Ok(())
    }

    /// A new frequency `w` (Hz) at the end of the last cycle; a lagging servo follows it later.
    fn begin_next_cycle(&mut self, seg: &mut Segment<'_>, w: f64) -> Result<(), CoreError> {
        let m = seg.model;
        self.new_cycle(w);
        let drive = Drive { omega_hz: w, t_start: self.t };
        if m.delay > 0.0 {
            self.servo_behind.push_back((self.t + m.delay, drive));
        } else {
            seg.drive = drive;
        }
        self.t_cycle_end = self.t + 1.0 / w;
        seg.regime = regime_of(&seg.eval(self.t, &self.y), m);
        self.restart(seg)
    }

    /// Records the apexes the observer saw in passing (non-terminal ones).
    fn record_passing_apexes(&mut self, seg: &Segment<'_>, rec: &mut Recorder<'_>) {
        for (ta, ya) in rec.apexes.drain(..) {
            let (_, foot) = seg.model.knee_and_foot(&ya);
            let c = self.open_cycle();
            if c.apex_height_m.is_none() {
                c.apex_height_m = Some(foot[1] - seg.terrain.height(foot[0]));
            }
            self.push_event(ta, EventKind::Apex, &ya);
        }
    }

    /// The delayed servo starts following the next cycle: its target's rate jumps.
    fn servo_follows_next_cycle(&mut self, seg: &mut Segment<'_>) {
        self.t = self.solver.t();
        self.y = *self.solver.y();
        seg.drive = self.servo_behind.pop_front().expect("a switch was due").1;
        seg.regime = regime_of(&seg.eval(self.t, &self.y), seg.model);
    }

    /// The cycle ran to its end time.
    fn complete_cycle(&mut self) {
        self.t = self.solver.t();
        self.y = *self.solver.y();
        let (t, y) = (self.t, self.y);
        self.close_cycle().completed = true;
        self.push_event(t, EventKind::CycleEnd, &y);
        self.k += 1;
    }

    /// Ends the open cycle at the current time and state.
    fn close_cycle(&mut self) -> &mut CycleRecord {
        let (t, x) = (self.t, self.y[0]);
        let c = self.open_cycle();
        c.t_end = t;
        c.x_end = x;
        c
    }

    /// Applies the reaction of the guard that fired at the current time and state; true if it
    /// ended the episode (a failure, or the terminal apex).
    fn handle_event(&mut self, seg: &mut Segment<'_>, rec: &mut Recorder<'_>, reaction: Reaction) -> bool {
        let before = seg.regime;
        match reaction {
            Reaction::Fail(f) => self.failure = Some(f),
            Reaction::Edge(step) => self.cross_edge(seg, rec, step),
            Reaction::Switch(_) => {} // the regime below changes
            Reaction::Touchdown => self.touchdown(seg, rec),
            Reaction::Liftoff => self.liftoff(seg, rec),
            Reaction::Apex => self.apex(seg, rec),
            Reaction::FootStops => self.foot_stops(seg),
            Reaction::Slip => self.slip(seg),
        }
        if let Some(f) = self.failure {
            let (t, y) = (self.t, self.y);
            self.push_event(t, EventKind::Failure(f), &y);
            self.close_cycle().failure = Some(f);
            return true;
        }
        if self.stopped_at_apex {
            self.close_cycle();
            return true;
        }
        // Every flag from the state, except the one whose guard just hit zero: the state cannot
        // tell its side, the crossing can.
        let e = seg.eval(self.t, &self.y);
        let mut regime = regime_of(&e, seg.model);
        if let Reaction::Switch(cross) = reaction {
            cross(&before, &e, &mut regime);
        }
        seg.regime = regime;
        false
    }

    /// The foot crossed onto the level `step` (±1) from its own: a trip if that level is above
    /// the foot and higher, a lift-off if the ground fell away under a foot in contact.
    fn cross_edge(&mut self, seg: &mut Segment<'_>, rec: &mut Recorder<'_>, step: isize) {
        let (t, y) = (self.t, self.y);
        let new_level = seg.level.checked_add_signed(step).expect("level 0 has no edge behind it");
        let (old, new) = (seg.ground, seg.terrain.level(new_level));
        let (_, foot) = seg.model.knee_and_foot(&y);
        self.push_event(t, EventKind::TerrainEdge, &y);
        seg.set_level(new_level);
        if foot[1] < new {
            if new > old {
                self.failure = Some(Failure::Tripped);
            }
        } else if seg.contact != Contact::Flight {
            self.leave_ground(seg, rec);
        }
    }

    /// The foot meets the ground: it slides the way it moves. The cycle's first touchdown sets
    /// its gait (1 if the commanded hip swings the foot backward).
    fn touchdown(&mut self, seg: &mut Segment<'_>, rec: &mut Recorder<'_>) {
        let (t, y, m) = (self.t, self.y, seg.model);
        let e = seg.eval(t, &y);
        seg.contact = Contact::Slide(SlideDir::of(e.foot_vel[0]));
        self.push_event(t, EventKind::Touchdown, &y);
        let (_, thd_dot) = seg.drive.target(m, t);
        let c = self.open_cycle();
        if c.touchdown_s.is_none() {
            c.touchdown_s = Some(t);
            c.gait = Some(if m.s1 * thd_dot < 0.0 { 1 } else { 2 });
        }
        rec.watch_apex = false;
    }

    /// The foot lifts off; the first lift-off after the cycle's touchdown is its lift-off time.
    fn liftoff(&mut self, seg: &mut Segment<'_>, rec: &mut Recorder<'_>) {
        self.leave_ground(seg, rec);
        let t = self.t;
        let c = self.open_cycle();
        if c.touchdown_s.is_some() && c.liftoff_s.is_none() {
            c.liftoff_s = Some(t);
        }
    }

    /// Flight begins, and with it the watch for an apex.
    fn leave_ground(&mut self, seg: &mut Segment<'_>, rec: &mut Recorder<'_>) {
        seg.contact = Contact::Flight;
        let (t, y) = (self.t, self.y);
        self.push_event(t, EventKind::Liftoff, &y);
        rec.watch_apex = true;
    }

    /// A terminal apex (the run stops at the first apex after a lift-off); one before any
    /// lift-off is the start state's own and passes.
    fn apex(&mut self, seg: &Segment<'_>, rec: &Recorder<'_>) {
        if rec.watch_apex {
            let (t, y) = (self.t, self.y);
            let (_, foot) = seg.model.knee_and_foot(&y);
            let c = self.open_cycle();
            c.apex_height_m.get_or_insert(foot[1] - seg.terrain.height(foot[0]));
            self.push_event(t, EventKind::Apex, &y);
            self.stopped_at_apex = true;
        }
    }

    /// A sliding foot stopped: static friction holds it if it can, else it slides back.
    fn foot_stops(&mut self, seg: &mut Segment<'_>) {
        let (t, y) = (self.t, self.y);
        let Contact::Slide(dir) = seg.contact else { unreachable!("only a slide watches the foot stopping") };
        let e = Segment { contact: Contact::Stick, ..*seg }.eval(t, &y);
        if e.gx.abs() <= seg.model.mu_stick * e.gy && e.gy > 0.0 {
            seg.contact = Contact::Stick;
            self.push_event(t, EventKind::Stick, &y);
        } else {
            seg.contact = Contact::Slide(match dir {
                SlideDir::Forward => SlideDir::Backward,
                SlideDir::Backward => SlideDir::Forward,
            });
            self.push_event(t, EventKind::SlideReverse, &y);
        }
    }

    /// A sticking foot breaks free.
    fn slip(&mut self, seg: &mut Segment<'_>) {
        let (t, y) = (self.t, self.y);
        seg.contact = slip_contact(&seg.eval(t, &y));
        self.push_event(t, EventKind::Slip, &y);
    }

    /// Restarts the integrator after an event or a cycle boundary.
    fn restart(&mut self, seg: &mut Segment<'_>) -> Result<(), CoreError> {
        let (t, y) = (self.t, self.y);
        // A force that jumps at a restart (a stop engaging, the servo's rate changing with ω)
        // can leave the stick force beyond static friction already: the foot slips at once.
        if seg.contact == Contact::Stick {
            let e = seg.eval(t, &y);
            if e.gx.abs() > seg.model.mu_stick * e.gy {
                seg.contact = slip_contact(&e);
                self.push_event(t, EventKind::Slip, &y);
            }
        }
        if t == self.t_prev {
            self.restarts_here += 1;
            if self.restarts_here > MAX_RESTARTS_AT_ONE_TIME {
                return Err(CoreError::Chattering { t, restarts: MAX_RESTARTS_AT_ONE_TIME, state: y });
            }
        } else {
            self.restarts_here = 0;
        }
        self.solver.start(&*seg, t, y)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::simulate;

    fn robot() -> Robot {
        Robot::new(RobotParams::default()).unwrap()
    }

    /// Stepping cycle by cycle reproduces `simulate` field for field, to the bit: on flat ground,
    /// and on steps where the run trips part-way.
    #[test]
    fn stepping_equals_simulate_to_the_bit() {
        let robot = robot();
        let omegas = [2.7, 2.5, 3.1, 1.9, 3.3, 2.7, 2.9, 2.1];
        let opts = SimOptions { sample_rate_hz: Some(250.0), record_events: true, until: Until::AllCycles };
        let steps = Terrain::three_steps(0.03).unwrap();
        for terrain in [Terrain::flat(), steps] {
            let start = Start { y0: 0.04, xdot0: 0.1 };
            let whole = simulate(&robot, &terrain, &start, &omegas, &opts).unwrap();
            let mut ep = Episode::new(&robot, &terrain, start, opts).unwrap();
            for &w in &omegas {
                let c = ep.advance(w).unwrap().clone();
                assert_eq!(c, whole.cycles[c.index - 1]);
                if ep.is_over() {
                    break;
                }
            }
            assert_eq!(ep.finish(), whole);
        }
    }

    #[test]
    fn a_trip_ends_the_episode_and_further_cycles_are_refused() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.08).unwrap();
        let mut ep = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        while !ep.is_over() {
            assert!(ep.cycles().len() < 40, "an 8 cm step should stop the robot");
            ep.advance(2.7).unwrap();
        }
        assert!(ep.failure().is_some());
        let msg = ep.advance(2.7).unwrap_err().to_string();
        assert!(msg.contains("episode") && msg.contains("is over"), "{msg}");
        let c = ep.cycles().last().unwrap();
        assert!(!c.completed && c.failure == ep.failure());
    }

    /// More than `MAX_RESTARTS_AT_ONE_TIME` restarts without time advancing is chattering, an
    /// error naming the time; as many as that are allowed, and time moving on clears the count.
    #[test]
    fn restarts_at_one_instant_past_the_limit_are_chattering() {
        let (robot, terrain) = (robot(), Terrain::flat());
        let mut ep = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        ep.advance(2.7).unwrap();
        let st = &mut ep.st;
        let mut seg = Segment {
            model: &robot.model,
            terrain: &terrain,
            contact: st.contact,
            regime: st.regime,
            drive: st.drive,
            level: st.level,
            ground: st.ground,
            apex_terminal: false,
        };
        st.t_prev = st.t - 0.1;
        st.restart(&mut seg).unwrap();
        st.t_prev = st.t;
        for _ in 0..MAX_RESTARTS_AT_ONE_TIME {
            st.restart(&mut seg).unwrap();
        }
        let t = st.t;
        match st.restart(&mut seg).unwrap_err() {
            CoreError::Chattering { t: at, restarts, .. } => assert_eq!((at, restarts), (t, MAX_RESTARTS_AT_ONE_TIME)),
            e => panic!("not chattering: {e}"),
        }
        st.t_prev = t - 0.1;
        st.restart(&mut seg).unwrap();
        assert_eq!(st.restarts_here, 0);
    }

    #[test]
    fn state_before_the_first_cycle_is_the_start_apex_at_rest() {
        let robot = robot();
        let ep = Episode::new(&robot, Terrain::flat(), Start { y0: 0.05, xdot0: 0.3 }, SimOptions::default()).unwrap();
        let y = ep.state();
        let (_, foot) = robot.model().knee_and_foot(y);
        assert!((foot[1] - 0.05).abs() < 1e-12, "foot clearance {}", foot[1]);
        assert_eq!((y[4], y[5], y[6], y[7]), (0.3, 0.0, 0.0, 0.0));
        assert_eq!(ep.distance(), 0.0);
    }

    #[test]
    fn bad_frequency_and_start_are_named() {
        let robot = robot();
        let mut ep = Episode::new(&robot, Terrain::flat(), Start::default(), SimOptions::default()).unwrap();
        let msg = ep.advance(f64::NAN).unwrap_err().to_string();
        assert!(msg.contains("omega = NaN"), "{msg}");
        assert!(ep.advance(0.0).unwrap_err().to_string().contains("omega = 0"));
        // A refused frequency leaves the episode untouched.
        assert!(ep.cycles().is_empty() && !ep.is_over());
        let bad = Episode::new(&robot, Terrain::flat(), Start { y0: -0.01, xdot0: 0.0 }, SimOptions::default());
        assert!(bad.unwrap_err().to_string().contains("y0 = -0.01"));
    }
}
