//! The model-predictive controller: at every cycle start it simulates its own model of the robot
//! a few motor cycles ahead, from the state it observes and the ground it sees, and plays the
//! first frequency of the best branch.
//!
//! The search (default: three levels, the benchmark's controller of docs/generalization.md):
//! every action of `actions_hz` for one cycle; the `expand` surviving branches that got farthest
//! are expanded by every action at each level but the last two; every branch of the second-last
//! level is scored by how many actions survive one more cycle after it, then by its distance;
//! the first action of the best branch is played (ties to the earlier branch: the farther, then
//! the lower frequencies). Without a scored branch it plays the surviving first action that got
//! farthest, and without one of those action 0.
//!
//! What it knows is a choice, not the plant: the robot it plans with ([`ModelPredictive::new`]),
//! how far ahead it sees the ground (`preview_m`, flat beyond), and the noise on the state it
//! observes ([`Noise`]), which a Kalman filter over the cycle map may clean before it plans
//! ([`FilterSettings`]). Its search tree is kept from one decision to the next: when the state
//! observed is the one its model predicted for the action it played, the branches it already
//! simulated under that action are reused, so a decision costs only the cycles it had not
//! simulated yet. With the model equal to the plant and the lookahead at the plant's tolerance,
//! the prediction is exact to the bit and the choices are those of a search from scratch.
//!
//! A decision's cycles go in batches of branches that do not depend on each other (the first
//! level, each expanded level, the next actions a scored branch's count visits whatever they
//! show); a shell may run each batch on its threads ([`LookaheadMap`],
//! [`ModelPredictive::set_lookahead_map`]), with the same choices and work counts as one after
//! the other.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::dynamics::DIM;
use crate::error::{check, CoreError};
use crate::learn::PAPER_ACTIONS_HZ;
use crate::params::RobotParams;
use crate::sim::{Episode, Robot, SimOptions, Start};
use crate::terrain::{Edge, Terrain};

use super::adaptive::SensorNoise;
use super::state_filter::{FilterSettings, StateFilter};
use super::{DecisionWork, Policy, View};

/// The controller's settings (a `--mpc` TOML file; every key optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcSettings {
    /// The frequencies it chooses among, Hz (default: the paper's ten, 1.5–3.3 Hz).
    pub actions_hz: Vec<f64>,
    /// Lookahead levels: motor cycles simulated ahead of each decision, 1–6 (default 3).
    pub depth: usize,
    /// Branches expanded further at each level before the last two (default 4).
    pub expand: usize,
    /// Relative tolerance of the lookahead simulation (default: the model robot's own
    /// `solver.rtol`); its absolute tolerance scales with it.
    pub rtol: Option<f64>,
    /// How far ahead of the hip it sees the ground, m; flat at the last level seen beyond
    /// (default: the whole terrain).
    pub preview_m: Option<f64>,
    /// Noise on the state it observes (default: none).
    pub noise: Option<Noise>,
    /// Filters the observed state before planning from it ([`FilterSettings`]; default: plans
    /// from the observation as it is).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter: Option<FilterSettings>,
    /// Keeps the search tree from one decision to the next where the model predicted the state
    /// observed (default true); false searches every decision afresh: the same choices, at more
    /// cost.
    pub reuse: bool,
}

impl Default for MpcSettings {
    fn default() -> Self {
        MpcSettings {
            actions_hz: PAPER_ACTIONS_HZ.to_vec(),
            depth: 3,
            expand: 4,
            rtol: None,
            preview_m: None,
            noise: None,
            filter: None,
            reuse: true,
        }
    }
}

/// Gaussian noise on the observed state, one standard deviation per kind of quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    /// On the hip's x and y, m.
    pub position_m: f64,
    /// On ẋ and ẏ, m/s.
    pub velocity_mps: f64,
    /// On θ1 and θ2, rad.
    pub angle_rad: f64,
    /// On θ̇1 and θ̇2, rad/s.
    pub rate_radps: f64,
    /// Seed of the noise stream.
    pub seed: u64,
}

impl Noise {
    /// The standard deviation of each entry of the state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`, in
    /// its unit.
    pub fn sigma(&self) -> [f64; DIM] {
        state_sigma(self.position_m, self.velocity_mps, self.angle_rad, self.rate_radps)
    }

    /// The spread without the draws: what a controller told of this noise knows of it.
    pub fn spread(&self) -> SensorNoise {
        SensorNoise {
            position_m: self.position_m,
            velocity_mps: self.velocity_mps,
            angle_rad: self.angle_rad,
            rate_radps: self.rate_radps,
        }
    }
}

/// One standard deviation per state entry `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` from one per kind of
/// quantity (position m, velocity m/s, angle rad, rate rad/s): the state's layout, kept here once.
pub(crate) fn state_sigma(position_m: f64, velocity_mps: f64, angle_rad: f64, rate_radps: f64) -> [f64; DIM] {
    let (p, v, a, r) = (position_m, velocity_mps, angle_rad, rate_radps);
    [p, p, a, a, v, v, r, r]
}

impl MpcSettings {
    /// Checks the settings; errors name the field (`mpc.depth`).
    pub fn validate(&self) -> Result<(), CoreError> {
        crate::sim::check_policy(&self.actions_hz)
            .map_err(|e| CoreError::invalid("mpc.actions_hz", format!("{:?}", self.actions_hz), &e.to_string()))?;
        if self.actions_hz.len() > 64 {
            return Err(CoreError::invalid("mpc.actions_hz", self.actions_hz.len(), "at most 64 actions"));
        }
        if !(1..=6).contains(&self.depth) {
            return Err(CoreError::invalid("mpc.depth", self.depth, "must be in 1..=6 cycles"));
        }
        if self.expand == 0 || self.expand > self.actions_hz.len() {
            return Err(CoreError::invalid("mpc.expand", self.expand, "must be in 1..=the number of actions"));
        }
        if let Some(r) = self.rtol {
            check("mpc.rtol", r, (1e-12..=1e-2).contains(&r), "must be in [1e-12, 1e-2]")?;
        }
        if let Some(p) = self.preview_m {
            check("mpc.preview_m", p, (0.0..=100.0).contains(&p), "must be in [0, 100] m")?;
        }
        if let Some(n) = &self.noise {
            for (field, v) in [
                ("mpc.noise.position_m", n.position_m),
                ("mpc.noise.velocity_mps", n.velocity_mps),
                ("mpc.noise.angle_rad", n.angle_rad),
                ("mpc.noise.rate_radps", n.rate_radps),
            ] {
                check(field, v, v.is_finite() && (0.0..=1.0).contains(&v), "must be in [0, 1]")?;
            }
        }
        self.filter.as_ref().map_or(Ok(()), FilterSettings::validate)
    }

    /// The most cycles one decision may simulate: `n` first actions, then `expand · n` per
    /// expanded level and `n` per scored branch.
    pub fn max_cycles_per_decision(&self) -> u64 {
        let (n, e) = (self.actions_hz.len() as u64, self.expand as u64);
        // Branches per level: n at the first, n under each of `expand` at the next ones.
        let mut width = n;
        let mut total = n;
        for _ in 2..self.depth {
            width = e.min(width) * n;
            total += width;
        }
        if self.depth > 1 {
            total += width * n;
        }
        total
    }
}

/// How far, in units of the lookahead's error tolerance, an observed state may lie from the
/// predicted one for the kept tree to be reused.
pub const REUSE_SCALE: f64 = 100.0;

/// The controller's own episodes: over its model robot and its view of the ground.
type Model = Episode<Arc<Robot>, Arc<Terrain>>;

/// A branch: the model after its cycle (`None` if the cycle failed), and the branches below it
/// simulated so far (`None`: not yet).
struct Node {
    after: Option<Model>,
    kids: Vec<Option<Node>>,
}

impl Node {
    fn new(after: Option<Model>, actions: usize) -> Self {
        Node { after, kids: (0..actions).map(|_| None).collect() }
    }

    /// Distance after this branch, m (−∞ for a failed one).
    fn distance(&self) -> f64 {
        self.after.as_ref().map_or(f64::NEG_INFINITY, |e| e.distance())
    }
}

/// The model-predictive controller as a policy: decides each cycle's frequency from the
/// observed state by searching its own model ([`MpcSettings`] says how).
pub struct ModelPredictive {
    settings: MpcSettings,
    model: Arc<Robot>,
    /// The whole terrain it would see without a preview limit; cropped per decision.
    terrain: Arc<Terrain>,
    /// The root of the tree kept from the last decision and the action played from it.
    kept: Option<(Node, usize)>,
    noise: Option<(ChaCha8Rng, [Normal<f64>; DIM])>,
    /// The filter of the observed state (`None`: planned from as observed).
    filter: Option<StateFilter>,
    /// The state the last decision planned from (the filter's estimate, or the observation).
    planned_from: Option<[f64; DIM]>,
    /// The shell's map over a batch of lookahead cycles (`None`: one after the other).
    map: Option<Arc<dyn LookaheadMap>>,
    /// The frequency played before a new model was set ([`ModelPredictive::set_model`]), Hz:
    /// the model resumed at the next decision follows it for a lagging servo.
    resumed_after: Option<f64>,
    work: DecisionWork,
    /// Each decision's own work, in order.
    per_decision: Vec<DecisionWork>,
    /// How the last decision's search ranked each first action.
    scores: Vec<ActionScore>,
}

/// How a decision's search ranked one first action: what the controller knew of it when it
/// chose (the soft labels of `python -m hopper.dagger --target scores`). Only the branches the
/// search visited count, so for an action it did not expand `cycles` is a lower bound, and
/// `next_survivors` is one where its count stopped early (it could not beat the best).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionScore {
    /// Most lookahead cycles a branch starting with it survived, 0..=depth: 0 where its first
    /// cycle failed; depth − 1 or more where one of its branches was scored (survived depth − 1
    /// cycles); depth where some action survived one more cycle after one of those.
    pub cycles: usize,
    /// Most actions surviving one cycle after one of its scored branches (the controller's
    /// count; 0 without a scored branch).
    pub next_survivors: usize,
    /// Progress of the hip of its best scored branch (most next survivors, then farthest), or of
    /// its first cycle without one, from the decision's state, m; −∞ where its first cycle failed.
    pub progress_m: f64,
}

impl ActionScore {
    /// The controller's rule over a decision's `scores` at lookahead `depth`: an action with a
    /// scored branch (`cycles ≥ depth − 1`) beats one without; among those, more
    /// `next_survivors`, then more `progress_m`; among those without, a first cycle survived,
    /// then more `progress_m`; ties to the lower index (action 0 when every first cycle fails).
    /// Returns the index of the action it plays.
    pub fn best(scores: &[ActionScore], depth: usize) -> usize {
        let key = |s: &ActionScore| {
            let scored = depth > 1 && s.cycles + 1 >= depth;
            (scored, s.next_survivors, s.cycles > 0)
        };
        let mut best = 0;
        for (a, s) in scores.iter().enumerate().skip(1) {
            let (k, b) = (key(s), key(&scores[best]));
            if k > b || (k == b && s.progress_m > scores[best].progress_m) {
                best = a;
            }
        }
        best
    }
}

/// What a controller was and what its decisions cost: the `controller` of a simulation
/// document it played.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerRecord {
    /// Its settings.
    pub settings: MpcSettings,
    /// The robot it planned with (the lookahead tolerance applied).
    pub model: RobotParams,
    /// Decisions taken.
    pub decisions: u64,
    /// Work of all of them.
    pub work: DecisionWork,
    /// Work of each, in order.
    pub per_decision: Vec<DecisionWork>,
}

impl ModelPredictive {
    /// A controller planning with robot `model` (its robot TOML, e.g. `--mpc-robot`) over
    /// `terrain` (what it will see of it is `settings.preview_m`). The lookahead tolerance
    /// replaces the model's `solver.rtol` and scales its `solver.atol` alike.
    pub fn new(settings: MpcSettings, model: RobotParams, terrain: Terrain) -> Result<Self, CoreError> {
        settings.validate()?;
        let mut model = model.resolved()?;
        if let Some(r) = settings.rtol {
            model.solver.atol *= r / model.solver.rtol;
            model.solver.rtol = r;
        }
        let noise = match &settings.noise {
            Some(n) => {
                let normal = n.sigma().map(|s| Normal::new(0.0, s).expect("a validated, finite sigma"));
                Some((ChaCha8Rng::seed_from_u64(n.seed), normal))
            }
            None => None,
        };
        let filter =
            settings.filter.as_ref().and_then(|f| StateFilter::new(f, settings.noise.as_ref().map(Noise::sigma)));
        Ok(ModelPredictive {
            filter,
            planned_from: None,
            settings,
            model: Arc::new(Robot::new(model)?),
            terrain: Arc::new(terrain),
            kept: None,
            noise,
            map: None,
            resumed_after: None,
            work: DecisionWork::default(),
            per_decision: vec![],
            scores: vec![],
        })
    }

    /// Runs each batch of independent lookahead cycles through `map` (a shell's thread pool);
    /// `None` runs them one after the other. The choices and work counts stay the same.
    pub fn set_lookahead_map(&mut self, map: Option<Arc<dyn LookaheadMap>>) {
        self.map = map;
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The robot it plans with.
    pub fn model(&self) -> &Robot {
        &self.model
    }

    /// Plans from now on with robot `model` (an adapted estimate, [`super::Adaptive`]), the
    /// lookahead tolerance applied as in [`ModelPredictive::new`]; the kept tree, simulated on
    /// the old model, is forgotten (the next decision resumes the new model at the state it
    /// observes, told the frequency played last).
    pub fn set_model(&mut self, model: RobotParams) -> Result<(), CoreError> {
        let mut model = model.resolved()?;
        if let Some(r) = self.settings.rtol {
            model.solver.atol *= r / model.solver.rtol;
            model.solver.rtol = r;
        }
        self.model = Arc::new(Robot::new(model)?);
        self.resumed_after = self.kept.take().map(|(_, a)| self.settings.actions_hz[a]);
        Ok(())
    }

    /// The last cycle was played at `omega_hz` Hz by a decision other than this planner's (the
    /// adapting controller's ensemble, [`super::Adaptive`]): the kept tree is forgotten and the
    /// next decision resumes its model at the state it observes, told that frequency.
    pub fn played_elsewhere(&mut self, omega_hz: f64) {
        self.kept = None;
        self.resumed_after = Some(omega_hz);
        if let Some(f) = &mut self.filter {
            f.played(omega_hz);
        }
    }

    /// Decisions taken so far.
    pub fn decisions(&self) -> u64 {
        self.per_decision.len() as u64
    }

    /// Its settings, model and the work of every decision so far.
    pub fn record(&self) -> ControllerRecord {
        ControllerRecord {
            settings: self.settings.clone(),
            model: self.model.params().clone(),
            decisions: self.decisions(),
            work: self.work,
            per_decision: self.per_decision.clone(),
        }
    }

    /// The state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` its model predicted for the end of the cycle it
    /// last decided, under the action it chose (`None` before its first decision, or where its
    /// model predicted that cycle to fail).
    pub fn prediction(&self) -> Option<&[f64; DIM]> {
        let (root, played) = self.kept.as_ref()?;
        root.kids[*played].as_ref()?.after.as_ref().map(|ep| ep.state())
    }

    /// How the last decision's search ranked each first action, in the order of `actions_hz`
    /// (empty before the first decision, and after a [`ModelPredictive::shield`] decision that
    /// did not search); [`ActionScore::best`] of them is the action it chose.
    pub fn scores(&self) -> &[ActionScore] {
        &self.scores
    }

    /// The most lookahead cycles, 0..=`depth`, that some branch starting with first action
    /// `action` survives from the last decision's state: what the whole tree under it says,
    /// searching the branches the decision did not (their cycles count in its work and in the
    /// last decision's). The shield of a DAgger rollout asks it of the student's action
    /// ([`super::dagger::RolloutSpec::shield`]). Errors name the field: an `action` out of range,
    /// or no decision yet.
    pub fn survives(&mut self, action: usize) -> Result<usize, CoreError> {
        let n = self.settings.actions_hz.len();
        if action >= n {
            return Err(CoreError::invalid("action", action, &format!("must be below the {n} actions")));
        }
        let Some((mut root, played)) = self.kept.take() else {
            return Err(CoreError::invalid("survives", "before a decision", "needs a decision to judge from"));
        };
        let before = self.work;
        let deepest = self.deepest(&mut root, &mut vec![action]);
        self.kept = Some((root, played));
        if let Some(last) = self.per_decision.last_mut() {
            last.cycles_simulated += self.work.cycles_simulated - before.cycles_simulated;
            last.rhs_evals += self.work.rhs_evals - before.rhs_evals;
        }
        deepest
    }

    /// The most cycles some branch extending `path` survives, up to `depth`, depth first; the
    /// branches already simulated come first, and it stops at the first that lasts `depth`.
    fn deepest(&mut self, root: &mut Node, path: &mut Vec<usize>) -> Result<usize, CoreError> {
        let (n, depth, len) = (self.settings.actions_hz.len(), self.settings.depth, path.len());
        self.expand(root, &[(&path[..len - 1], path[len - 1])])?;
        let node = node_at(root, path);
        if node.after.is_none() {
            return Ok(len - 1);
        }
        if len == depth {
            return Ok(depth);
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by_key(|&b| node.kids[b].as_ref().map_or(2, |k| usize::from(k.after.is_none())));
        let mut best = len;
        for b in order {
            path.push(b);
            best = best.max(self.deepest(root, path)?);
            path.pop();
            if best == depth {
                break;
            }
        }
        Ok(best)
    }

    /// The action nearest `action` in the order of `actions_hz` (the lower of two as near) some
    /// branch of which survives the whole lookahead from the last decision's state
    /// ([`ModelPredictive::survives`]), if any: the least change of a shield. Errors as
    /// `survives`'s.
    pub fn least_change(&mut self, action: usize) -> Result<Option<usize>, CoreError> {
        let (n, depth) = (self.settings.actions_hz.len(), self.settings.depth);
        for d in 1..n {
            for b in [action.checked_sub(d), Some(action + d).filter(|&b| b < n)].into_iter().flatten() {
                if self.survives(b)? == depth {
                    return Ok(Some(b));
                }
            }
        }
        Ok(None)
    }

    /// The controller as a shield of another policy's `proposed` action (an index into
    /// `actions_hz`) at cycle `cycle`, from the observed state `y` (as [`ModelPredictive::decide`]
    /// takes them): `proposed` where some branch under it survives the whole lookahead, else the
    /// controller's own choice where that is `proposed`, else the least change that has a way on
    /// ([`ModelPredictive::least_change`]), else the controller's choice. Only the judging is
    /// simulated where `proposed` has a way on, the search and the least change only where it has
    /// none, so a shield decision costs a few cycles where the student is right. Returns the
    /// action played and whether it overrode `proposed`; the action counts as decided (the next
    /// decision reuses the tree under it), and its work is this decision's. It plays what a DAgger
    /// rollout's shield plays ([`super::dagger::RolloutSpec::shield`]), whose expert decides first.
    pub fn shield(&mut self, cycle: usize, y: &[f64; DIM], proposed: usize) -> Result<(usize, bool), CoreError> {
        let n = self.settings.actions_hz.len();
        if proposed >= n {
            return Err(CoreError::invalid("proposed", proposed, &format!("must be below the {n} actions")));
        }
        let y = self.observe(y);
        let before = self.work;
        let y = self.estimate(cycle, &y)?;
        let view = self.view(y[0])?;
        let root = self.root(cycle, &y, view)?;
        self.kept = Some((root, proposed));
        self.per_decision.push(DecisionWork::default());
        self.scores.clear();
        let depth = self.settings.depth;
        let (played, overridden) = if self.survives(proposed)? == depth {
            (proposed, false)
        } else {
            let (mut root, _) = self.kept.take().expect("kept above");
            let chosen = self.search(&mut root);
            self.kept = Some((root, proposed));
            let chosen = chosen?;
            if chosen == proposed {
                (proposed, false)
            } else {
                (self.least_change(proposed)?.unwrap_or(chosen), true)
            }
        };
        if let Some((_, a)) = &mut self.kept {
            *a = played;
        }
        if let Some(f) = &mut self.filter {
            f.played(self.settings.actions_hz[played]);
        }
        *self.per_decision.last_mut().expect("pushed above") = DecisionWork {
            cycles_simulated: self.work.cycles_simulated - before.cycles_simulated,
            rhs_evals: self.work.rhs_evals - before.rhs_evals,
        };
        Ok((played, overridden))
    }

    /// The state `y` as its view of the state reads it: with its settings' noise drawn.
    fn observe(&mut self, y: &[f64; DIM]) -> [f64; DIM] {
        let mut y = *y;
        if let Some((rng, normals)) = &mut self.noise {
            for (v, n) in y.iter_mut().zip(normals.iter()) {
                *v += n.sample(rng);
            }
        }
        y
    }

    /// Forgets the kept tree (a new episode begins).
    pub fn reset(&mut self) {
        self.kept = None;
        self.resumed_after = None;
        self.planned_from = None;
        if let Some(f) = &mut self.filter {
            f.reset();
        }
    }

    /// The state `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` the last decision planned from: with a
    /// [`FilterSettings`] filter its estimate, else the state observed (`None` before the first).
    pub fn planned_from(&self) -> Option<&[f64; DIM]> {
        self.planned_from.as_ref()
    }

    /// The index into `actions_hz` of cycle `cycle`'s action, from the observed state `y`
    /// (`[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]`; before the first cycle, the start state with θ̇1 = 0).
    pub fn decide(&mut self, cycle: usize, y: &[f64; DIM]) -> Result<usize, CoreError> {
        let y = self.observe(y);
        let before = self.work;
        let y = self.estimate(cycle, &y)?;
        let view = self.view(y[0])?;
        let mut root = self.root(cycle, &y, view)?;
        let a = self.search(&mut root)?;
        if let Some(f) = &mut self.filter {
            f.played(self.settings.actions_hz[a]);
        }
        self.per_decision.push(DecisionWork {
            cycles_simulated: self.work.cycles_simulated - before.cycles_simulated,
            rhs_evals: self.work.rhs_evals - before.rhs_evals,
        });
        self.kept = Some((root, a));
        Ok(a)
    }

    /// The state a decision at cycle `cycle` plans from, given the observed `y` (noise already
    /// drawn): with a filter ([`FilterSettings`]) its estimate, the filter advanced by this
    /// cycle, else `y` itself. [`ModelPredictive::decide`] calls it; a caller that decides a
    /// cycle another way (the adapting controller's ensemble) calls it instead, then tells the
    /// frequency played ([`ModelPredictive::played_elsewhere`]), so the filter sees every cycle.
    /// The filter's cycles count in the controller's work.
    pub fn estimate(&mut self, cycle: usize, y: &[f64; DIM]) -> Result<[f64; DIM], CoreError> {
        let mut y = *y;
        if self.filter.is_some() {
            let view = self.view(y[0])?;
            let mut work = DecisionWork::default();
            if let Some(f) = &mut self.filter {
                y = f.estimate(&self.model, &view, cycle, &y, &mut work);
            }
            self.work.cycles_simulated += work.cycles_simulated;
            self.work.rhs_evals += work.rhs_evals;
        }
        self.planned_from = Some(y);
        Ok(y)
    }

    /// The frequency of [`ModelPredictive::decide`]'s action, Hz.
    pub fn decide_hz(&mut self, cycle: usize, y: &[f64; DIM]) -> Result<f64, CoreError> {
        let a = self.decide(cycle, y)?;
        Ok(self.settings.actions_hz[a])
    }

    /// The ground as seen from a hip at `x` m: the whole terrain, or its edges up to
    /// `preview_m` ahead with the last level seen beyond.
    pub(crate) fn view(&self, x: f64) -> Result<Arc<Terrain>, CoreError> {
        let Some(p) = self.settings.preview_m else { return Ok(self.terrain.clone()) };
        let seen: Vec<Edge> = self.terrain.edges.iter().take_while(|s| s.x <= x + p).cloned().collect();
        if seen.len() == self.terrain.edges.len() {
            return Ok(self.terrain.clone());
        }
        Ok(Arc::new(Terrain::new(&self.terrain.name, seen)?))
    }

    /// The tree to search from the observed state `y`: the kept branch that predicted `y` on the
    /// same view of the ground, else a fresh root re-anchored to `y` (or, with nothing kept
    /// mid-run, resumed at `y`).
    fn root(&mut self, cycle: usize, y: &[f64; DIM], view: Arc<Terrain>) -> Result<Node, CoreError> {
        let n = self.settings.actions_hz.len();
        if cycle == 0 {
            return Ok(Node::new(Some(self.start_episode(y, view)?), n));
        }
        let Some((mut parent, played)) = self.kept.take() else {
            let mut ep = Episode::resume(self.model.clone(), view, *y, SimOptions::default())?;
            if let Some(hz) = self.resumed_after.take() {
                ep.set_previous_cycle(hz)?;
            }
            return Ok(Node::new(Some(ep), n));
        };
        // The branch the robot took: the one whose prediction it is (whichever action was
        // played), else the one the controller chose, re-anchored.
        let same_view = |ep: &Model| Arc::ptr_eq(&view, ep.terrain_source());
        let hit = (0..n).find(|&a| match &parent.kids[a] {
            Some(Node { after: Some(ep), .. }) => self.settings.reuse && same_view(ep) && self.predicted(ep.state(), y),
            _ => false,
        });
        if let Some(a) = hit {
            return Ok(parent.kids[a].take().expect("found above"));
        }
        let ep = match parent.kids[played].take() {
            Some(Node { after: Some(ep), .. }) => ep,
            // It predicted a failure: re-anchor the model it decided from.
            _ => parent.after.take().expect("a searched root has a model"),
        };
        Ok(Node::new(Some(reanchor(ep, y, view)?), n))
    }

    /// Whether the observed state `y` is the `predicted` one: to the bit at the model's own
    /// tolerance, else within [`REUSE_SCALE`] times the lookahead's error tolerance per entry.
    fn predicted(&self, predicted: &[f64; DIM], y: &[f64; DIM]) -> bool {
        if predicted == y {
            return true;
        }
        let Some(rtol) = self.settings.rtol else { return false };
        let atol = self.model.params().solver.atol;
        predicted.iter().zip(y).all(|(p, o)| (p - o).abs() <= REUSE_SCALE * (atol + rtol * p.abs().max(o.abs())))
    }

    /// The model before the first cycle, from the observed start state.
    fn start_episode(&self, y: &[f64; DIM], view: Arc<Terrain>) -> Result<Model, CoreError> {
        // y[1] = (ground + l_nom) + y0 at the start; the difference is exact (Sterbenz), so the
        // model's start state is the observed one to the bit.
        let base = view.height(0.0) + self.model.model().l_nom;
        let start = Start { y0: (y[1] - base).max(1e-6), xdot0: y[4].clamp(-10.0, 10.0) };
        let opts = SimOptions::default();
        Episode::new(self.model.clone(), view, start, opts)
    }

    /// Simulates every branch of `wanted` (the path to its parent and its action) not simulated
    /// yet: one batch of independent cycles, handed to the shell's [`LookaheadMap`] when one is
    /// set. Which cycles a batch holds never depends on the map, so neither do the work counts.
    fn expand(&mut self, root: &mut Node, wanted: &[(&[usize], usize)]) -> Result<(), CoreError> {
        let n = self.settings.actions_hz.len();
        let todo: Vec<(&[usize], usize)> =
            wanted.iter().copied().filter(|&(path, a)| node_at(root, path).kids[a].is_none()).collect();
        if todo.is_empty() {
            return Ok(());
        }
        let outs = {
            let hz = &self.settings.actions_hz;
            let jobs: Vec<(Option<&Model>, f64)> =
                todo.iter().map(|&(path, a)| (node_at(root, path).after.as_ref(), hz[a])).collect();
            let run = |i: usize| Lookahead::of(jobs[i].0, jobs[i].1);
            match &self.map {
                Some(map) => map.map(jobs.len(), &run),
                None => (0..jobs.len()).map(run).collect(),
            }
        };
        if outs.len() != todo.len() {
            return Err(CoreError::invalid(
                "mpc lookahead map",
                outs.len(),
                &format!("results for a batch of {} cycles: must be one per cycle", todo.len()),
            ));
        }
        for (&(path, a), out) in todo.iter().zip(outs) {
            if out.simulated {
                self.work.cycles_simulated += 1;
                self.work.rhs_evals += out.rhs_evals;
            }
            node_mut(root, path).kids[a] = Some(Node::new(out.after, n));
        }
        Ok(())
    }

    /// The search of the module's documentation from `root`; returns the action to play. The
    /// cycles go in batches of branches that do not depend on each other: the first level, each
    /// expanded level, and in each scored branch the next actions its count visits whatever
    /// they show (the same cycles the count would visit one by one).
    fn search(&mut self, root: &mut Node) -> Result<usize, CoreError> {
        let (n, depth, width) = (self.settings.actions_hz.len(), self.settings.depth, self.settings.expand);
        let firsts: Vec<(&[usize], usize)> = (0..n).map(|a| (&[][..], a)).collect();
        self.expand(root, &firsts)?;
        let base = root.distance();
        self.scores = (0..n)
            .map(|a| {
                let alive = kid(root, a).after.is_some();
                ActionScore { cycles: alive as usize, next_survivors: 0, progress_m: kid(root, a).distance() - base }
            })
            .collect();
        // Surviving first actions, farthest first (the stable sort keeps lower frequencies first).
        let mut firsts: Vec<usize> = (0..n).filter(|&a| kid(root, a).after.is_some()).collect();
        firsts.sort_by(|&a, &b| kid(root, b).distance().total_cmp(&kid(root, a).distance()));
        if depth == 1 || firsts.is_empty() {
            return Ok(firsts.first().copied().unwrap_or(0));
        }
        // The branches to score: paths of actions, farthest first, level by level.
        let mut scored: Vec<Vec<usize>> = firsts.iter().map(|&a| vec![a]).collect();
        for _ in 3..=depth {
            let wanted: Vec<(&[usize], usize)> =
                scored.iter().take(width).flat_map(|path| (0..n).map(move |a| (path.as_slice(), a))).collect();
            self.expand(root, &wanted)?;
            let mut next = vec![];
            for path in scored.iter().take(width) {
                for a in 0..n {
                    if kid(node_at(root, path), a).after.is_some() {
                        let s = &mut self.scores[path[0]];
                        s.cycles = s.cycles.max(path.len() + 1);
                        next.push([path.as_slice(), &[a]].concat());
                    }
                }
            }
            let dist = |p: &Vec<usize>| node_at(root, p).distance();
            next.sort_by(|p, q| dist(q).total_cmp(&dist(p)));
            scored = next;
        }
        // The best scored branch has the most surviving next actions, then the farthest
        // distance, then comes first. Visiting branches farthest first, a later one wins only
        // with strictly more survivors, so the count stops once it cannot get there.
        let mut best: Option<(usize, usize)> = None; // (first action, survivors)
        let mut seen = vec![false; n];
        for path in &scored {
            // Its action's first scored branch is its farthest: its progress until one has more
            // next survivors.
            let progress = node_at(root, path).distance() - base;
            let s = &mut self.scores[path[0]];
            if !seen[path[0]] {
                seen[path[0]] = true;
                (s.cycles, s.progress_m) = (s.cycles.max(depth - 1), progress);
            }
            let need = best.map_or(0, |(_, s)| s + 1);
            if need > n {
                // Nothing can beat the best: the remaining branches are only recorded as scored.
                continue;
            }
            // With `survivors` among the first `a` actions, the count visits every action up
            // to n + survivors − need even if all of them fail: one batch.
            let (mut survivors, mut a) = (0, 0);
            while a < n && survivors + (n - a) >= need {
                let last = (n + survivors - need).min(n - 1);
                let wanted: Vec<(&[usize], usize)> = (a..=last).map(|b| (path.as_slice(), b)).collect();
                self.expand(root, &wanted)?;
                survivors += (a..=last).filter(|&b| kid(node_at(root, path), b).after.is_some()).count();
                a = last + 1;
            }
            let s = &mut self.scores[path[0]];
            if survivors > s.next_survivors {
                (s.cycles, s.next_survivors, s.progress_m) = (depth, survivors, progress);
            }
            if survivors >= need {
                best = Some((path[0], survivors));
            }
        }
        Ok(best.map(|b| b.0).or_else(|| firsts.first().copied()).unwrap_or(0))
    }
}

/// One lookahead cycle simulated for the controller: what a [`LookaheadMap`] returns.
pub struct Lookahead {
    /// The model after the cycle; `None` if it failed (or its parent had).
    after: Option<Model>,
    /// Whether a cycle was simulated (not for a failed parent).
    simulated: bool,
    /// Right-hand-side evaluations it took.
    rhs_evals: u64,
}

impl Lookahead {
    /// One cycle at `omega_hz` Hz after `parent` (nothing after a failed parent).
    fn of(parent: Option<&Model>, omega_hz: f64) -> Self {
        let Some(parent) = parent else { return Lookahead { after: None, simulated: false, rhs_evals: 0 } };
        let mut e = parent.clone();
        let rhs = e.counters().rhs_evals;
        let survived = e.advance(omega_hz).is_ok() && !e.is_over();
        let rhs_evals = e.counters().rhs_evals - rhs;
        Lookahead { after: survived.then_some(e), simulated: true, rhs_evals }
    }
}

/// How the shell runs a batch of a decision's independent lookahead cycles (on a thread pool,
/// say); the core itself runs them one after the other. The choices and the work counts do not
/// depend on it.
pub trait LookaheadMap: Send + Sync {
    /// `run(i)` for every `i` in `0..count`, the results in the order of `i`.
    fn map(&self, count: usize, run: &(dyn Fn(usize) -> Lookahead + Sync)) -> Vec<Lookahead>;
}

impl Policy for ModelPredictive {
    /// The frequency of [`ModelPredictive::decide`]'s action from the view's state; the robot and
    /// terrain of the view are the plant's, which it does not read: it plans on its own model
    /// and its own view of the terrain given at construction.
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        self.decide_hz(view.cycle, view.state)
    }

    fn max_cycles(&self) -> Option<usize> {
        None
    }

    fn work(&self) -> DecisionWork {
        self.work
    }
}

/// Branch `a` under `node`, once expanded.
fn kid(node: &Node, a: usize) -> &Node {
    node.kids[a].as_ref().expect("expanded before it is read")
}

/// The branch at `path` under `root`, to expand.
fn node_mut<'n>(root: &'n mut Node, path: &[usize]) -> &'n mut Node {
    path.iter().fold(root, |node, &a| node.kids[a].as_mut().expect("a path runs through expanded branches"))
}

/// The branch at `path` under `root`.
fn node_at<'n>(root: &'n Node, path: &[usize]) -> &'n Node {
    path.iter().fold(root, |node, &a| node.kids[a].as_ref().expect("a path runs through expanded branches"))
}

/// `ep` moved to the observed state `y` over the ground `view`.
fn reanchor(mut ep: Model, y: &[f64; DIM], view: Arc<Terrain>) -> Result<Model, CoreError> {
    ep.replace_terrain(view);
    ep.set_state(*y)?;
    Ok(ep)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_PRESET;
    use crate::sim::{simulate, SimResult};

    fn robot() -> Robot {
        Robot::new(RobotParams::preset(DEFAULT_PRESET).unwrap()).unwrap()
    }

    /// Plays the controller on `robot` (also its model) for `cycles` cycles; the result and the
    /// controller.
    fn play(
        s: MpcSettings,
        robot: &Robot,
        terrain: &Terrain,
        start: Start,
        cycles: usize,
    ) -> (SimResult, ModelPredictive) {
        let mut mpc = ModelPredictive::new(s, robot.params().clone(), terrain.clone()).unwrap();
        let mut ep = Episode::new(robot, terrain, start, SimOptions::default()).unwrap();
        for k in 0..cycles {
            let w = mpc.decide_hz(k, ep.state()).unwrap();
            ep.advance(w).unwrap();
            if ep.is_over() {
                break;
            }
        }
        (ep.finish(), mpc)
    }

    /// The whole tree of depth 3 under `ep`, every branch simulated and every survivor counted,
    /// then the rule of the module's documentation applied to it: the action to play.
    fn brute_force<'a>(ep: &Episode<&'a Robot, &'a Terrain>, hz: &[f64], expand: usize) -> usize {
        fn step<'a>(e: &Episode<&'a Robot, &'a Terrain>, w: f64) -> Option<Episode<&'a Robot, &'a Terrain>> {
            let mut e = e.clone();
            (e.advance(w).is_ok() && !e.is_over()).then_some(e)
        }
        let firsts: Vec<Option<_>> = hz.iter().map(|&w| step(ep, w)).collect();
        let mut order: Vec<usize> = (0..hz.len()).filter(|&a| firsts[a].is_some()).collect();
        let d = |a: usize| firsts[a].as_ref().unwrap().distance();
        order.sort_by(|&a, &b| d(b).total_cmp(&d(a)));
        // (first action, distance, survivors), in the order the rule breaks ties by.
        let mut pairs: Vec<(usize, f64, usize)> = vec![];
        for &a in order.iter().take(expand) {
            for &w2 in hz {
                if let Some(p) = step(firsts[a].as_ref().unwrap(), w2) {
                    let survivors = hz.iter().filter(|&&w3| step(&p, w3).is_some()).count();
                    pairs.push((a, p.distance(), survivors));
                }
            }
        }
        pairs.sort_by(|x, y| y.1.total_cmp(&x.1));
        let best = pairs.iter().enumerate().max_by(|(i, x), (j, y)| x.2.cmp(&y.2).then(j.cmp(i)));
        best.map(|(_, p)| p.0).or(order.first().copied()).unwrap_or(0)
    }

    /// Every first action's [`ActionScore`] over the whole tree of depth 3 under `ep`, every
    /// branch simulated and every survivor counted.
    fn whole_tree_scores<'a>(ep: &Episode<&'a Robot, &'a Terrain>, hz: &[f64]) -> Vec<ActionScore> {
        let step = |e: &Episode<&'a Robot, &'a Terrain>, w: f64| {
            let mut e = e.clone();
            (e.advance(w).is_ok() && !e.is_over()).then_some(e)
        };
        let base = ep.distance();
        let mut out = vec![];
        for &w1 in hz {
            let Some(first) = step(ep, w1) else {
                out.push(ActionScore { cycles: 0, next_survivors: 0, progress_m: f64::NEG_INFINITY });
                continue;
            };
            let mut s = ActionScore { cycles: 1, next_survivors: 0, progress_m: first.distance() - base };
            // Branches farthest first: the first with the most survivors is its best.
            let mut seconds: Vec<_> = hz.iter().filter_map(|&w2| step(&first, w2)).collect();
            seconds.sort_by(|p, q| q.distance().total_cmp(&p.distance()));
            for (i, p) in seconds.iter().enumerate() {
                let survivors = hz.iter().filter(|&&w3| step(p, w3).is_some()).count();
                if i == 0 || survivors > s.next_survivors {
                    let cycles = if survivors > 0 { 3 } else { 2 };
                    s = ActionScore {
                        cycles: cycles.max(s.cycles),
                        next_survivors: survivors,
                        progress_m: p.distance() - base,
                    };
                }
            }
            out.push(s);
        }
        out
    }

    #[test]
    fn its_choice_is_the_brute_force_enumeration_of_the_same_tree() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let hz = vec![1.7, 2.3, 2.7, 3.1];
        let s = MpcSettings { actions_hz: hz.clone(), expand: 2, ..MpcSettings::default() };
        let mut mpc = ModelPredictive::new(s, robot.params().clone(), terrain.clone()).unwrap();
        let mut ep = Episode::new(&robot, &terrain, Start { y0: 0.045, xdot0: 0.15 }, SimOptions::default()).unwrap();
        let mut chosen = vec![];
        for k in 0..8 {
            let a = mpc.decide(k, ep.state()).unwrap();
            assert_eq!(a, brute_force(&ep, &hz, 2), "cycle {k}");
            // Its scores rank its choice first, and say what the whole tree says of it.
            let scores = mpc.scores();
            assert_eq!(ActionScore::best(scores, 3), a, "cycle {k}: {scores:?}");
            let truth = whole_tree_scores(&ep, &hz);
            assert_eq!(scores[a], truth[a], "cycle {k}");
            for (s, t) in scores.iter().zip(&truth) {
                assert!(s.cycles <= t.cycles && s.next_survivors <= t.next_survivors, "cycle {k}: {s:?} {t:?}");
                assert_eq!(s.cycles == 0, t.cycles == 0, "cycle {k}: a first cycle fails in both or neither");
            }
            chosen.push(a);
            ep.advance(hz[a]).unwrap();
            if ep.is_over() {
                break;
            }
        }
        assert!(chosen.len() == 8 && chosen.iter().any(|&a| a != chosen[0]), "{chosen:?}");
        // Its search stopped early: fewer cycles than the whole tree (4 + 8 + 32 a decision).
        assert!(mpc.work().cycles_simulated < 8 * 44, "{:?}", mpc.work());
    }

    #[test]
    fn survives_is_what_the_whole_tree_says_and_changes_no_choice() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let hz = vec![1.7, 2.3, 2.7, 3.1];
        let s = MpcSettings { actions_hz: hz.clone(), expand: 2, ..MpcSettings::default() };
        let new = || ModelPredictive::new(s.clone(), robot.params().clone(), terrain.clone()).unwrap();
        let (mut judged, mut plain) = (new(), new());
        assert!(judged.survives(0).unwrap_err().to_string().starts_with("survives = before a decision"));
        let mut ep = Episode::new(&robot, &terrain, Start { y0: 0.045, xdot0: 0.15 }, SimOptions::default()).unwrap();
        let mut seen = [false; 4];
        for k in 0..8 {
            let a = judged.decide(k, ep.state()).unwrap();
            assert_eq!(a, plain.decide(k, ep.state()).unwrap(), "cycle {k}: judging changed a choice");
            let truth = whole_tree_scores(&ep, &hz);
            let before = judged.work().cycles_simulated;
            for (b, t) in truth.iter().enumerate() {
                let got = judged.survives(b).unwrap();
                assert_eq!(got, t.cycles, "cycle {k}, action {b}");
                seen[got] = true;
            }
            let last = judged.record().per_decision.last().copied().unwrap();
            let extra = judged.work().cycles_simulated - before;
            assert!(extra <= 4 * 4 * 4, "cycle {k}: {extra} cycles for four judgements");
            assert!(last.cycles_simulated >= extra, "the last decision carries the judging's cycles");
            ep.advance(hz[a]).unwrap();
            if ep.is_over() {
                break;
            }
        }
        // The case shows a failing first cycle or a short branch as well as whole survivors.
        assert!(seen[3] && (seen[0] || seen[1] || seen[2]), "{seen:?}");
        assert!(judged.work().cycles_simulated > plain.work().cycles_simulated);
        assert!(judged.survives(4).unwrap_err().to_string().starts_with("action = 4"));
    }

    /// Runs each batch backwards and keeps the batch sizes: a shell's map in another order.
    struct Backwards(std::sync::Mutex<Vec<usize>>);

    impl LookaheadMap for Backwards {
        fn map(&self, count: usize, run: &(dyn Fn(usize) -> Lookahead + Sync)) -> Vec<Lookahead> {
            self.0.lock().unwrap().push(count);
            let mut out: Vec<Lookahead> = (0..count).rev().map(run).collect();
            out.reverse();
            out
        }
    }

    #[test]
    fn a_search_mapped_in_batches_chooses_and_works_as_the_serial_one() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let start = Start { y0: 0.045, xdot0: 0.15 };
        let (serial, a) = play(MpcSettings::default(), &robot, &terrain, start, 8);
        let mut mpc = ModelPredictive::new(MpcSettings::default(), robot.params().clone(), terrain.clone()).unwrap();
        let batches = Arc::new(Backwards(std::sync::Mutex::new(vec![])));
        mpc.set_lookahead_map(Some(batches.clone()));
        let mut ep = Episode::new(&robot, &terrain, start, SimOptions::default()).unwrap();
        for k in 0..8 {
            let w = mpc.decide_hz(k, ep.state()).unwrap();
            ep.advance(w).unwrap();
            if ep.is_over() {
                break;
            }
        }
        assert_eq!(ep.finish(), serial);
        assert_eq!(mpc.record(), a.record());
        // Every simulated cycle went through the map, and some batches held many of them.
        let sizes = batches.0.lock().unwrap().clone();
        assert_eq!(sizes.iter().sum::<usize>() as u64, a.work().cycles_simulated);
        assert!(sizes.iter().any(|&c| c >= 10), "{sizes:?}");
    }

    #[test]
    fn a_kept_tree_gives_the_choices_of_a_search_afresh_for_less_work() {
        let robot = robot();
        let terrain = Terrain::flat();
        let start = Start { y0: 0.045, xdot0: 0.15 };
        let (kept, a) = play(MpcSettings::default(), &robot, &terrain, start, 12);
        let (afresh, b) = play(MpcSettings { reuse: false, ..MpcSettings::default() }, &robot, &terrain, start, 12);
        assert_eq!(kept, afresh);
        assert_eq!((a.decisions(), b.decisions()), (12, 12));
        assert!(a.work().cycles_simulated * 5 < b.work().cycles_simulated * 4, "{:?} against {:?}", a.work(), b.work());
        assert!(a.work().rhs_evals < b.work().rhs_evals);
    }

    #[test]
    fn it_survives_a_start_no_fixed_frequency_survives_and_replays_open_loop() {
        // From y0 = 0.045 m at 0.15 m/s on flat ground no frequency of the action set lasts 20
        // cycles on its own; choosing among them cycle by cycle does.
        let robot = robot();
        let flat = Terrain::flat();
        let start = Start { y0: 0.045, xdot0: 0.15 };
        let hz = PAPER_ACTIONS_HZ;
        let fixed = hz
            .iter()
            .filter(|&&w| {
                simulate(&robot, &flat, &start, &[w; 20], &SimOptions::default()).unwrap().outcome.cycles_completed
                    == 20
            })
            .count();
        assert_eq!(fixed, 0, "{fixed} fixed frequencies lasted 20 cycles");
        let (mpc, _) = play(MpcSettings::default(), &robot, &flat, start, 20);
        assert_eq!((mpc.outcome.status, mpc.outcome.cycles_completed), (crate::sim::Status::Completed, 20));
        assert!(mpc.outcome.distance > 1.0, "{:?}", mpc.outcome);
        let omegas: Vec<f64> = mpc.cycles.iter().map(|c| c.omega_hz).collect();
        let replay = simulate(&robot, &flat, &start, &omegas, &SimOptions::default()).unwrap();
        assert_eq!(replay.outcome, mpc.outcome);
    }

    #[test]
    fn a_short_preview_sees_flat_ground_beyond_it() {
        let robot = robot();
        // A 6 cm riser 1.5 m ahead: with 0.5 m of preview the first decisions cannot see it.
        let far = Terrain::new("far", vec![Edge { x: 1.5, height: 0.06 }]).unwrap();
        let s = MpcSettings { preview_m: Some(0.5), ..MpcSettings::default() };
        let (seen, _) = play(s.clone(), &robot, &far, Start::default(), 3);
        let (flat, _) = play(MpcSettings::default(), &robot, &Terrain::flat(), Start::default(), 3);
        let hz = |r: &SimResult| r.cycles.iter().map(|c| c.omega_hz).collect::<Vec<_>>();
        assert_eq!(hz(&seen), hz(&flat));
        let mpc = ModelPredictive::new(s, robot.params().clone(), far.clone()).unwrap();
        assert!(mpc.view(0.0).unwrap().edges.is_empty());
        assert_eq!(mpc.view(1.2).unwrap().edges, far.edges);
    }

    #[test]
    fn seeded_noise_repeats_and_costs_it_the_kept_tree() {
        let robot = robot();
        let noise = |seed| Noise { position_m: 0.002, velocity_mps: 0.02, angle_rad: 0.017, rate_radps: 0.17, seed };
        let s = |seed| MpcSettings { noise: Some(noise(seed)), ..MpcSettings::default() };
        let (a, ma) = play(s(1), &robot, &Terrain::flat(), Start::default(), 6);
        let (b, _) = play(s(1), &robot, &Terrain::flat(), Start::default(), 6);
        assert_eq!(a, b);
        let (exact, me) = play(MpcSettings::default(), &robot, &Terrain::flat(), Start::default(), 6);
        assert!(ma.work().cycles_simulated > me.work().cycles_simulated, "{:?} against {:?}", ma.work(), me.work());
        assert_eq!(a.outcome.cycles_completed, exact.outcome.cycles_completed);
    }

    #[test]
    fn its_prediction_is_the_plant_state_when_its_model_is_the_plant() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let mut mpc = ModelPredictive::new(MpcSettings::default(), robot.params().clone(), terrain.clone()).unwrap();
        assert!(mpc.prediction().is_none());
        let mut ep = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        let mut other = RobotParams::preset(DEFAULT_PRESET).unwrap();
        other.hip.kp *= 0.7;
        other.hip.kd *= 0.7;
        let other = Robot::new(other).unwrap();
        let mut off = Episode::new(&other, &terrain, Start::default(), SimOptions::default()).unwrap();
        let mut gap = 0.0f64;
        for k in 0..4 {
            let w = mpc.decide_hz(k, ep.state()).unwrap();
            let predicted = *mpc.prediction().expect("a surviving choice");
            ep.advance(w).unwrap();
            assert_eq!(&predicted, ep.state(), "cycle {k}");
            off.advance(w).unwrap();
            gap = gap.max((off.state()[0] - predicted[0]).abs());
        }
        // A robot other than the model, played the same frequencies, does not end there.
        assert!(gap > 1e-4, "{gap}");
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |s: MpcSettings| s.validate().unwrap_err().to_string();
        assert!(bad(MpcSettings { depth: 0, ..MpcSettings::default() }).contains("mpc.depth = 0"));
        assert!(bad(MpcSettings { expand: 11, ..MpcSettings::default() }).contains("mpc.expand = 11"));
        assert!(bad(MpcSettings { actions_hz: vec![], ..MpcSettings::default() }).contains("mpc.actions_hz"));
        assert!(bad(MpcSettings { rtol: Some(0.5), ..MpcSettings::default() }).contains("mpc.rtol = 0.5"));
        assert!(bad(MpcSettings { preview_m: Some(-1.0), ..MpcSettings::default() }).contains("mpc.preview_m = -1"));
        let n = Noise { position_m: f64::NAN, velocity_mps: 0.0, angle_rad: 0.0, rate_radps: 0.0, seed: 0 };
        assert!(bad(MpcSettings { noise: Some(n), ..MpcSettings::default() }).contains("mpc.noise.position_m = NaN"));
        assert_eq!(MpcSettings::default().max_cycles_per_decision(), 10 + 40 + 400);
        assert_eq!(MpcSettings { depth: 1, ..MpcSettings::default() }.max_cycles_per_decision(), 10);
        assert_eq!(MpcSettings { depth: 2, ..MpcSettings::default() }.max_cycles_per_decision(), 110);
    }

    #[test]
    fn a_model_resumed_from_a_state_mid_run_predicts_the_next_cycle() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let mut plant = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        for w in [2.7, 2.3, 2.5] {
            plant.advance(w).unwrap();
        }
        let y = *plant.state();
        let mut model = Episode::resume(&robot, &terrain, y, SimOptions::default()).unwrap();
        assert_eq!((model.state(), model.distance()), (&y, 0.0));
        plant.advance(2.7).unwrap();
        model.advance(2.7).unwrap();
        let (p, m) = (plant.state(), model.state());
        assert!((p[0] - m[0]).abs() < 1e-4 && (p[1] - m[1]).abs() < 1e-4, "{p:?} against {m:?}");
        // A controller asked mid-run with nothing kept resumes its model there.
        let mut mpc = ModelPredictive::new(MpcSettings::default(), robot.params().clone(), terrain.clone()).unwrap();
        let a = mpc.decide(4, p).unwrap();
        assert!(a < PAPER_ACTIONS_HZ.len() && mpc.work().cycles_simulated >= 10);
        assert!(Episode::resume(&robot, &terrain, [f64::INFINITY; DIM], SimOptions::default()).is_err());
    }

    #[test]
    fn a_model_re_anchored_to_its_own_state_runs_on_to_the_bit() {
        let robot = robot();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let mut a = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        for w in [2.7, 2.3] {
            a.advance(w).unwrap();
        }
        let mut b = a.clone();
        b.set_state(*a.state()).unwrap();
        a.advance(3.1).unwrap();
        b.advance(3.1).unwrap();
        assert_eq!(a.state(), b.state());
        let fresh = Episode::new(&robot, &terrain, Start::default(), SimOptions::default()).unwrap();
        let mut fresh = fresh;
        assert!(fresh.set_state([0.0; DIM]).unwrap_err().to_string().contains("between two cycles"));
        let mut y = *b.state();
        y[3] = f64::NAN;
        assert!(b.set_state(y).unwrap_err().to_string().contains("state[3] = NaN"));
    }
}
