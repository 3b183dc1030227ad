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

use super::segment::*;
use super::{
    slip_contact, Counters, CycleRecord, EventKind, EventRecord, Failure, Outcome, Recorder, Robot, SimOptions,
    SimResult, Start, Trajectory, Until, MAX_RESTARTS_AT_ONE_TIME,
};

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
        check("omega", omega_hz, omega_hz > 0.0 && omega_hz <= 100.0, "must be in (0, 100] Hz")?;
        if self.st.over {
            return Err(CoreError::invalid(
                "episode",
                self.outcome().status,
                "is over (a failure, the first apex or an error ended it); start a new one",
            ));
        }
        let (robot, terrain) = (self.robot.borrow(), self.terrain.borrow());
        let result = self.st.run_cycle(robot, terrain, omega_hz);
        if result.is_err() {
            self.st.over = true;
        }
        result?;
        Ok(self.st.cycles.last().expect("a cycle was begun"))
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
            status: st.failure.map_or("completed", Failure::name).to_string(),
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

    /// Begins cycle `k` at `w` Hz and integrates until it ends or the episode does.
    fn run_cycle(&mut self, robot: &Robot, terrain: &Terrain, w: f64) -> Result<(), CoreError> {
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

    fn integrate_cycle(
        &mut self,
        robot: &Robot,
        seg: &mut Segment<'_>,
        rec: &mut Recorder<'_>,
        w: f64,
    ) -> Result<(), CoreError> {
        let m = seg.model;
        let terrain = seg.terrain;
        if !self.begun {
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
        } else {
            self.new_cycle(w);
            let drive = Drive { omega_hz: w, t_start: self.t };
            if m.delay > 0.0 {
                self.servo_behind.push_back((self.t + m.delay, drive));
            } else {
                seg.drive = drive;
            }
            self.t_cycle_end = self.t + 1.0 / w;
            seg.regime = regime_of(&seg.eval(self.t, &self.y), m);
            self.restart(seg)?;
        }

        loop {
            self.segments += 1;
            rec.contact = seg.contact;
            let t_stop = self.servo_behind.front().map_or(self.t_cycle_end, |&(at, _)| at.min(self.t_cycle_end));
            let stop = self.solver.solve(&*seg, &*seg, t_stop, rec)?;
            // Apexes the observer saw in passing.
            for (ta, ya) in rec.apexes.drain(..) {
                let (_, foot) = m.knee_and_foot(&ya);
                let c = self.open_cycle();
                if c.apex_height_m.is_none() {
                    c.apex_height_m = Some(foot[1] - terrain.height(foot[0]));
                }
                self.push_event(ta, EventKind::Apex, &ya);
            }
            self.t_prev = self.t;
            match stop {
                Stop::Reached if t_stop < self.t_cycle_end => {
                    // The delayed servo starts following the next cycle: its target's rate jumps.
                    self.t = self.solver.t();
                    self.y = *self.solver.y();
                    seg.drive = self.servo_behind.pop_front().expect("a switch was due").1;
                    seg.regime = regime_of(&seg.eval(self.t, &self.y), m);
                }
                Stop::Reached => {
                    self.t = self.solver.t();
                    self.y = *self.solver.y();
                    let (t, y) = (self.t, self.y);
                    let c = self.open_cycle();
                    c.t_end = t;
                    c.x_end = y[0];
                    c.completed = true;
                    self.push_event(t, EventKind::CycleEnd, &y);
                    self.k += 1;
                    return Ok(());
                }
                Stop::Event { index, t: te, y: ye } => {
                    self.t = te;
                    self.y = ye;
                    if self.handle_event(seg, rec, index) {
                        self.over = true;
                        return Ok(());
                    }
                }
            }
            self.restart(seg)?;
        }
    }

    /// Applies the event with guard `index` at the current time and state; true if it ended the
    /// episode (a failure, or the terminal apex).
    fn handle_event(&mut self, seg: &mut Segment<'_>, rec: &mut Recorder<'_>, index: usize) -> bool {
        let (m, terrain) = (seg.model, seg.terrain);
        let (t, y) = (self.t, self.y);
        let before = seg.regime;
        let mut fired_regime: Option<usize> = None;
        match index {
            KNEE_TOUCH => self.failure = Some(Failure::KneeTouch),
            BODY_TOUCH => self.failure = Some(Failure::BodyTouch),
            FLEX_LIMIT => self.failure = Some(Failure::KneeFlexLimit),
            EXT_LIMIT => self.failure = Some(Failure::KneeExtLimit),
            EDGE_AHEAD | EDGE_BEHIND => {
                let new_level = if index == EDGE_AHEAD { seg.level + 1 } else { seg.level - 1 };
                let (old, new) = (seg.ground, terrain.level(new_level));
                let (_, foot) = m.knee_and_foot(&y);
                self.push_event(t, EventKind::TerrainEdge, &y);
                seg.set_level(new_level);
                if foot[1] < new {
                    if new > old {
                        self.failure = Some(Failure::Tripped);
                    }
                } else if seg.contact != Contact::Flight {
                    // The ground fell away under the foot.
                    seg.contact = Contact::Flight;
                    self.push_event(t, EventKind::Liftoff, &y);
                    rec.watch_apex = true;
                }
            }
            SW_FLEX | SW_EXT | SW_SPRING | SW_HIP => fired_regime = Some(index),
            GROUND if seg.contact == Contact::Flight => {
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
            GROUND => {
                seg.contact = Contact::Flight;
                self.push_event(t, EventKind::Liftoff, &y);
                let c = self.open_cycle();
                if c.touchdown_s.is_some() && c.liftoff_s.is_none() {
                    c.liftoff_s = Some(t);
                }
                rec.watch_apex = true;
            }
            APEX_OR_DAMPING if seg.contact == Contact::Flight => {
                // Terminal only when the run stops at the first apex.
                if rec.watch_apex {
                    let (_, foot) = m.knee_and_foot(&y);
                    let c = self.open_cycle();
                    c.apex_height_m.get_or_insert(foot[1] - terrain.height(foot[0]));
                    self.push_event(t, EventKind::Apex, &y);
                    self.stopped_at_apex = true;
                }
            }
            APEX_OR_DAMPING => fired_regime = Some(APEX_OR_DAMPING),
            _ => match seg.contact {
                Contact::Slide(dir) => {
                    // The foot stopped: static friction holds it if it can.
                    let e = Segment { contact: Contact::Stick, ..*seg }.eval(t, &y);
                    if e.gx.abs() <= m.mu_stick * e.gy && e.gy > 0.0 {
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
                _ => {
                    // Friction λ > 0 held the foot against sliding back: it slides back.
                    seg.contact = slip_contact(&seg.eval(t, &y));
                    self.push_event(t, EventKind::Slip, &y);
                }
            },
        }
        if let Some(f) = self.failure {
            self.push_event(t, EventKind::Failure(f), &y);
            let c = self.open_cycle();
            c.t_end = t;
            c.x_end = y[0];
            c.failure = Some(f);
            return true;
        }
        if self.stopped_at_apex {
            let c = self.open_cycle();
            c.t_end = t;
            c.x_end = y[0];
            return true;
        }
        // Every flag from the state, except the one whose guard just hit zero: the state cannot
        // tell its side, the crossing can.
        let e = seg.eval(t, &y);
        let mut regime = regime_of(&e, m);
        match fired_regime {
            Some(SW_FLEX) => regime.flex_stop = !before.flex_stop,
            Some(SW_EXT) => regime.ext_stop = !before.ext_stop,
            Some(SW_SPRING) => regime.taut = !before.taut,
            Some(SW_HIP) => {
                regime.hip_saturated = match before.hip_saturated {
                    0 if e.hip_torque_raw > 0.0 => 1,
                    0 => -1,
                    _ => 0,
                }
            }
            Some(APEX_OR_DAMPING) => regime.ground_damped = !before.ground_damped,
            _ => {}
        }
        seg.regime = regime;
        false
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
                return Err(CoreError::Numerical(crate::ode::OdeError::InvalidStart(format!(
                    "events chatter at t = {t} s (more than {MAX_RESTARTS_AT_ONE_TIME} restarts), state {y:?}"
                ))));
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
