//! What a feedback policy sees at the start of a motor cycle: the robot's state in coordinates
//! that do not grow with distance, and the ground just ahead of the foot.
//!
//! One definition for every user (the Gymnasium environment, feedback learners). The vector is,
//! in order ([`Observation::names`]):
//!
//! | # | name | unit | bounds |
//! |---|---|---|---|
//! | 0 | `foot_clearance`: foot height above the ground under it | m | [−0.5, 1.5] |
//! | 1, 2 | `xdot`, `ydot`: hip velocity | m/s | [−10, 10] |
//! | 3 | `theta1`: hip angle | rad | [−π, π] |
//! | 4 | `theta2`: knee angle | rad | [0, π] |
//! | 5, 6 | `theta1dot`, `theta2dot`: joint rates | rad/s | [−500, 500] |
//! | 7… | `ground_ahead_<d>`: ground height at `d` m ahead of the foot minus the foot's height | m | [−2, 2] |
//!
//! Values beyond the bounds (only a run already failing gets there) are clipped to them, so the
//! vector always lies in its box. Before an episode's first cycle θ̇1 reads 0 (see
//! [`crate::sim::Episode::state`]).
//!
//! A policy may also read its own past ([`History`]): after the vector above, for each of the
//! last `k` cycles, newest first, the seven state entries observed at that cycle's start and
//! the frequency it played (`past<j>_<name>`, `past<j>_omega_hz`, Hz in [0, 100]). What a
//! cycle's outcome says about the robot (a slipping foot, a lagging hip) is there, so a policy
//! can adapt to a robot it does not see. Cycles not yet run read 0 in every entry.

use std::collections::VecDeque;
use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::dynamics::DIM;
use crate::error::{check, CoreError};
use crate::sim::Robot;
use crate::terrain::Terrain;

/// Bounds of the seven state entries, in order.
const STATE_BOUNDS: [(f64, f64); 7] =
    [(-0.5, 1.5), (-10.0, 10.0), (-10.0, 10.0), (-PI, PI), (0.0, PI), (-500.0, 500.0), (-500.0, 500.0)];
/// Names of the seven state entries, in order.
pub(crate) const STATE_NAMES: [&str; 7] =
    ["foot_clearance", "xdot", "ydot", "theta1", "theta2", "theta1dot", "theta2dot"];
/// Bounds of every ground-ahead entry, m.
const AHEAD_BOUNDS: (f64, f64) = (-2.0, 2.0);
/// Most look-ahead points.
pub const MAX_AHEAD: usize = 32;

/// Which observation: the state entries and the look-ahead distances.
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    ahead_m: Vec<f64>,
}

impl Default for Observation {
    /// Look-ahead points 0.1, 0.2, 0.3, 0.4 and 0.5 m.
    fn default() -> Self {
        Observation { ahead_m: vec![0.1, 0.2, 0.3, 0.4, 0.5] }
    }
}

impl Observation {
    /// Ground heights at these distances ahead of the foot (m, each in [0, 5], at most
    /// [`MAX_AHEAD`]; none is allowed).
    pub fn new(ahead_m: Vec<f64>) -> Result<Self, CoreError> {
        if ahead_m.len() > MAX_AHEAD {
            return Err(CoreError::invalid("ahead", ahead_m.len(), &format!("at most {MAX_AHEAD} points")));
        }
        for (i, &d) in ahead_m.iter().enumerate() {
            check(&format!("ahead[{i}]"), d, (0.0..=5.0).contains(&d), "must be in [0, 5] m")?;
        }
        Ok(Observation { ahead_m })
    }

    /// The look-ahead distances, m.
    pub fn ahead(&self) -> &[f64] {
        &self.ahead_m
    }

    /// Entries in the vector.
    pub fn len(&self) -> usize {
        STATE_NAMES.len() + self.ahead_m.len()
    }

    /// Never: the state entries are always there.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The entries' names, in order (`ground_ahead_0.1`, … for the look-ahead points).
    pub fn names(&self) -> Vec<String> {
        let ahead = self.ahead_m.iter().map(|d| format!("ground_ahead_{d}"));
        STATE_NAMES.iter().map(|s| s.to_string()).chain(ahead).collect()
    }

    /// Lower and upper bounds of every entry, in the entries' units.
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let all = STATE_BOUNDS.iter().copied().chain(std::iter::repeat_n(AHEAD_BOUNDS, self.ahead_m.len()));
        all.unzip()
    }

    /// Writes the observation of state `y` (`[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`) of `robot` over
    /// `terrain` into `out` (cleared first).
    pub fn observe(&self, robot: &Robot, terrain: &Terrain, y: &[f64; DIM], out: &mut Vec<f64>) {
        let (_, foot) = robot.model().knee_and_foot(y);
        out.clear();
        out.push(foot[1] - terrain.height(foot[0]));
        out.extend_from_slice(&[y[4], y[5], y[2], y[3], y[6], y[7]]);
        out.extend(self.ahead_m.iter().map(|d| terrain.height(foot[0] + d) - foot[1]));
        let (lo, hi) = self.bounds();
        for ((v, lo), hi) in out.iter_mut().zip(lo).zip(hi) {
            // A NaN cannot come from a finite state; clamp keeps it NaN rather than hide it.
            *v = v.clamp(lo, hi);
        }
    }
}

/// Entries one past cycle adds: the seven state entries and the frequency played.
pub const HISTORY_ENTRIES: usize = STATE_NAMES.len() + 1;
/// Most past cycles a [`History`] holds.
pub const MAX_HISTORY: usize = 8;
/// Bounds of a past cycle's frequency, Hz.
const OMEGA_BOUNDS: (f64, f64) = (0.0, 100.0);

/// The last cycles' observed start states and played frequencies, appended to an
/// [`Observation`] vector (module doc); empty with `cycles` = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    cycles: usize,
    /// Newest first, at most `cycles` rows.
    rows: VecDeque<[f64; HISTORY_ENTRIES]>,
}

impl History {
    /// A history of the last `cycles` cycles (0..=[`MAX_HISTORY`]; 0: none).
    pub fn new(cycles: usize) -> Result<Self, CoreError> {
        if cycles > MAX_HISTORY {
            return Err(CoreError::invalid("history_cycles", cycles, &format!("must be in 0..={MAX_HISTORY}")));
        }
        Ok(History { cycles, rows: VecDeque::with_capacity(cycles) })
    }

    /// Past cycles it reads.
    pub fn cycles(&self) -> usize {
        self.cycles
    }

    /// Entries it appends.
    pub fn len(&self) -> usize {
        self.cycles * HISTORY_ENTRIES
    }

    /// Whether it appends nothing.
    pub fn is_empty(&self) -> bool {
        self.cycles == 0
    }

    /// The entries' names, in order (`past1_foot_clearance`, …, `past1_omega_hz`, `past2_…`).
    pub fn names(&self) -> Vec<String> {
        let row = || STATE_NAMES.iter().copied().chain(["omega_hz"]);
        (1..=self.cycles).flat_map(|j| row().map(move |n| format!("past{j}_{n}"))).collect()
    }

    /// Lower and upper bounds of every entry, in the entries' units.
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let row = STATE_BOUNDS.iter().copied().chain([OMEGA_BOUNDS]);
        row.cycle().take(self.len()).unzip()
    }

    /// Forgets every cycle: an episode begins.
    pub fn clear(&mut self) {
        self.rows.clear();
    }

    /// Records a cycle played at `omega_hz` Hz from the start whose [`Observation`] vector is
    /// `observed` (its first seven entries are kept).
    pub fn record(&mut self, observed: &[f64], omega_hz: f64) {
        if self.cycles == 0 {
            return;
        }
        let mut row = [0.0; HISTORY_ENTRIES];
        row[..STATE_NAMES.len()].copy_from_slice(&observed[..STATE_NAMES.len()]);
        row[STATE_NAMES.len()] = omega_hz.clamp(OMEGA_BOUNDS.0, OMEGA_BOUNDS.1);
        if self.rows.len() == self.cycles {
            self.rows.pop_back();
        }
        self.rows.push_front(row);
    }

    /// Sets the frequency of the newest cycle recorded to `omega_hz` Hz: what the cycle played
    /// where another policy overrode the one that recorded it (DAgger's mixed rollouts).
    pub fn set_last_omega(&mut self, omega_hz: f64) {
        if let Some(row) = self.rows.front_mut() {
            row[STATE_NAMES.len()] = omega_hz.clamp(OMEGA_BOUNDS.0, OMEGA_BOUNDS.1);
        }
    }

    /// Appends its entries to `out`, newest cycle first, zeros for cycles not yet run.
    pub fn append_to(&self, out: &mut Vec<f64>) {
        for row in &self.rows {
            out.extend_from_slice(row);
        }
        out.resize(out.len() + (self.cycles - self.rows.len()) * HISTORY_ENTRIES, 0.0);
    }
}

/// One observation quantity and the edges a feedback learner cuts it at
/// ([`crate::learn::feedback::Discretiser`]): values below `edges[0]` fall in cell 0,
/// values in `[edges[j − 1], edges[j])` in cell `j`, values from the last edge on in the last
/// cell, so `edges.len() + 1` cells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinSpec {
    /// An [`Observation`] entry name: `foot_clearance`, `xdot`, `ydot`, `theta1`, `theta2`,
    /// `theta1dot`, `theta2dot`, or `ground_ahead_<d>` for the ground `d` m ahead of the foot
    /// (d in [0, 5]).
    pub quantity: String,
    /// Strictly increasing, finite cut points, in the quantity's unit (m, m/s, rad, rad/s).
    pub edges: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::{Episode, SimOptions, Start};
    use crate::terrain::Edge;

    #[test]
    fn start_observation_reads_the_start_apex_and_the_step_ahead() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::new("s", vec![Edge { x: 0.25, height: 0.02 }]).unwrap();
        let ep = Episode::new(&robot, &terrain, Start { y0: 0.04, xdot0: 0.2 }, SimOptions::default()).unwrap();
        let obs = Observation::default();
        let mut v = vec![];
        obs.observe(&robot, &terrain, ep.state(), &mut v);
        assert_eq!(v.len(), 12);
        assert_eq!(obs.names()[7], "ground_ahead_0.1");
        let (_, foot) = robot.model().knee_and_foot(ep.state());
        assert!((v[0] - 0.04).abs() < 1e-12, "clearance {}", v[0]);
        let m = robot.model();
        assert_eq!(&v[1..7], &[0.2, 0.0, m.offset, m.rest, 0.0, 0.0]);
        // Points ahead of the foot before x = 0.25 see level 0, from it on the step.
        for (i, d) in obs.ahead().iter().enumerate() {
            let ground = if foot[0] + d >= 0.25 { 0.02 } else { 0.0 };
            assert!((v[7 + i] - (ground - 0.04)).abs() < 1e-12, "ahead {d}: {}", v[7 + i]);
        }
        assert!(v[7] < v[11], "the step must show up further ahead");
    }

    #[test]
    fn values_beyond_the_bounds_are_clipped() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let obs = Observation::new(vec![0.0]).unwrap();
        let mut v = vec![];
        obs.observe(&robot, &Terrain::flat(), &[0.0, 9.0, 0.0, 2.0, 50.0, -50.0, 1e4, -1e4], &mut v);
        let (lo, hi) = obs.bounds();
        assert_eq!(v, vec![1.5, 10.0, -10.0, 0.0, 2.0, 500.0, -500.0, -2.0]);
        assert!(v.iter().zip(&lo).zip(&hi).all(|((v, l), h)| l <= v && v <= h));
    }

    #[test]
    fn history_keeps_the_newest_cycles_first_and_zeros_before_them() {
        let mut h = History::new(2).unwrap();
        let mut out = vec![9.0];
        h.append_to(&mut out);
        assert_eq!(out, [vec![9.0], vec![0.0; 16]].concat(), "nothing run yet: zeros");
        let obs = |v: f64| vec![v; 12];
        h.record(&obs(1.0), 2.1);
        h.record(&obs(2.0), 2.3);
        h.record(&obs(3.0), 150.0);
        out.clear();
        h.append_to(&mut out);
        // Only the two newest remain, the newest first; the ahead entries are not kept, and
        // the frequency is clipped to its bounds.
        let row = |v: f64, hz: f64| [vec![v; 7], vec![hz]].concat();
        assert_eq!(out, [row(3.0, 100.0), row(2.0, 2.3)].concat());
        assert_eq!(h.names().len(), 16);
        assert_eq!(
            (h.names()[0].as_str(), h.names()[7].as_str(), h.names()[15].as_str()),
            ("past1_foot_clearance", "past1_omega_hz", "past2_omega_hz")
        );
        let (lo, hi) = h.bounds();
        assert_eq!((lo.len(), lo[7], hi[7], lo[8], hi[12]), (16, 0.0, 100.0, -0.5, PI));
        h.clear();
        out.clear();
        h.append_to(&mut out);
        assert_eq!(out, vec![0.0; 16]);
        let none = History::new(0).unwrap();
        assert!(none.is_empty() && none.names().is_empty());
        assert!(History::new(9).unwrap_err().to_string().contains("history_cycles = 9"));
    }

    #[test]
    fn bad_look_ahead_is_named() {
        assert!(Observation::new(vec![0.1, -0.2]).unwrap_err().to_string().contains("ahead[1] = -0.2"));
        assert!(Observation::new(vec![0.1; 40]).unwrap_err().to_string().contains("ahead = 40"));
    }
}
