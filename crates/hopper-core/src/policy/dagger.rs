//! DAgger's rollouts (Ross, Gordon & Bagnell 2011; `python -m hopper.dagger`): one episode
//! played by a student network mixed with the model-predictive expert, every cycle-start state
//! it visits recorded with the expert's action there (its label) and the action played.
//!
//! At each cycle start the expert (planning on its own model robot, which may differ from the
//! plant: a privileged teacher) labels the state, the student picks its action from its
//! observation, and one uniform draw `u` of the episode's stream decides which is played: the
//! expert's when `u < β`, else the student's. With no student (DAgger's round 0, behaviour
//! cloning) the expert plays every cycle; with no expert the student plays alone and nothing is
//! labelled (an evaluation). The draw is made every cycle whatever `β`, so the stream's
//! position is the cycle's index.
//!
//! The observation recorded may carry the last cycles ([`History`]): their start states and the
//! frequencies played, whoever chose them. A student that reads its past is told the expert's
//! action where that was played, so its input is the recorded one.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::mlp::{MlpPolicy, MlpStudent};
use super::model_predictive::ActionScore;
use super::{play, ModelPredictive, MpcSettings, Policy, View};
use crate::dynamics::DIM;
use crate::error::{check, CoreError};
use crate::observe::{History, Observation};
use crate::params::RobotParams;
use crate::score::EpisodeScore;
use crate::sim::{Robot, SimOptions, Start};
use crate::terrain::Terrain;

/// One rollout's request.
#[derive(Debug, Clone)]
pub struct RolloutSpec<'a> {
    /// The plant: the robot simulated.
    pub plant: &'a Robot,
    /// The ground it runs over (the expert sees all of it unless its settings limit the view).
    pub terrain: &'a Terrain,
    /// Where it starts.
    pub start: Start,
    /// Most motor cycles.
    pub max_cycles: usize,
    /// The expert's model robot and settings (`None`: no labels, the student plays alone).
    pub expert: Option<(RobotParams, MpcSettings)>,
    /// The student (`None`: the expert plays every cycle).
    pub student: Option<&'a MlpPolicy>,
    /// Probability of playing the expert's action at a cycle, in [0, 1].
    pub beta: f64,
    /// Seed of the mixing draws' stream.
    pub seed: u64,
    /// Stream of the mixing draws (one per rollout, e.g. its index).
    pub stream: u64,
    /// Look-ahead distances of the observations recorded (m; empty: the state entries alone).
    pub ahead_m: Vec<f64>,
    /// Past cycles the observations recorded carry after the look-ahead (0..=8; a student that
    /// reads its past and is mixed with the expert must read the same, and the same ahead).
    pub history_cycles: usize,
    /// The expert shields the student (SafeDAgger-like; needs both): where the student's action
    /// differs from the expert's and no branch under it survives the expert's whole lookahead
    /// ([`ModelPredictive::survives`]), the least change that has one is played instead: of the
    /// actions that do, the one nearest the student's in the order of `actions_hz` (the lower
    /// of two as near), or the expert's own where none does. `Rollout::shielded` records where.
    pub shield: bool,
}

/// What a rollout visited and did.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// The state at each cycle's start, `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` (m, rad, m/s, rad/s).
    pub states: Vec<[f64; DIM]>,
    /// The observation at each cycle's start (the spec's `ahead_m`), one vector per cycle; for a
    /// student that reads its past, playing alone, its whole input (its own look-ahead and history).
    pub observations: Vec<Vec<f64>>,
    /// The expert's action index at each cycle's start (empty without an expert).
    pub labels: Vec<usize>,
    /// How the expert's search ranked every action at each labelled state (one per label, in
    /// the order of `actions_hz`; [`ActionScore::best`] of each is its label).
    pub scores: Vec<Vec<ActionScore>>,
    /// The action index played at each cycle.
    pub played: Vec<usize>,
    /// With the shield, whether it played another action than the student's at each cycle (the
    /// least change, or the expert's own; empty without it).
    pub shielded: Vec<bool>,
    /// How far it got and how it ended.
    pub score: EpisodeScore,
    /// The expert's work.
    pub work: super::DecisionWork,
}

/// The mixing policy of one rollout.
struct Mixer {
    expert: Option<ModelPredictive>,
    student: Option<MlpStudent>,
    actions_hz: Vec<f64>,
    beta: f64,
    shield: bool,
    rng: ChaCha8Rng,
    observation: Observation,
    /// The cycles played, for the observations recorded.
    history: History,
    out: Rollout,
}

impl Policy for Mixer {
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        self.out.states.push(*view.state);
        if view.cycle == 0 {
            self.history.clear();
        }
        let student = self.student.as_mut().map(|s| s.action(view));
        // A student that reads its past, playing alone, is recorded with its whole input.
        let mut obs = vec![];
        match &self.student {
            Some(s) if s.reads_history() && self.expert.is_none() => obs.extend_from_slice(s.input()),
            _ => {
                self.observation.observe(view.robot, view.terrain, view.state, &mut obs);
                self.history.append_to(&mut obs);
            }
        }
        let label = match &mut self.expert {
            Some(e) => Some(e.decide(view.cycle, view.state)?),
            None => None,
        };
        let u = (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let mut shielded = false;
        let a = match (label, student) {
            (Some(l), Some(s)) => {
                if u < self.beta {
                    l
                } else if self.shield && s != l && self.survives(s)? < self.expert_depth() {
                    shielded = true;
                    self.nearest_way_on(s)?.unwrap_or(l)
                } else {
                    s
                }
            }
            (Some(l), None) => l,
            (None, Some(s)) => s,
            (None, None) => unreachable!("rollout checks that it has an expert or a student"),
        };
        if let (Some(l), Some(e)) = (label, &self.expert) {
            self.out.labels.push(l);
            self.out.scores.push(e.scores().to_vec());
        }
        self.out.played.push(a);
        if self.shield {
            self.out.shielded.push(shielded);
        }
        let hz = self.actions_hz[a];
        self.history.record(&obs, hz);
        self.out.observations.push(obs);
        if let Some(s) = &mut self.student {
            s.played(hz);
        }
        Ok(hz)
    }

    fn max_cycles(&self) -> Option<usize> {
        None
    }
}

impl Mixer {
    /// The expert's lookahead levels.
    fn expert_depth(&self) -> usize {
        self.expert.as_ref().map_or(0, |e| e.settings().depth)
    }

    /// How many lookahead cycles the student's action `a` survives, by the expert's search.
    fn survives(&mut self, a: usize) -> Result<usize, CoreError> {
        self.expert.as_mut().map_or(Ok(0), |e| e.survives(a))
    }

    /// The action nearest `a` whose branches survive the expert's whole lookahead, if any
    /// ([`ModelPredictive::least_change`]).
    fn nearest_way_on(&mut self, a: usize) -> Result<Option<usize>, CoreError> {
        self.expert.as_mut().map_or(Ok(None), |e| e.least_change(a))
    }
}

/// Plays one rollout (see the module's doc). Errors name the field: a `beta` outside [0, 1],
/// neither expert nor student, a student whose `actions_hz` differ from the expert's, a
/// student that reads its history mixed with an expert whose recorded observation is not its
/// input (another `history_cycles` or `ahead_m`; alone it plays as [`MlpStudent`] does), a
/// shield without both an expert and a student.
pub fn rollout(spec: &RolloutSpec<'_>) -> Result<Rollout, CoreError> {
    check("beta", spec.beta, (0.0..=1.0).contains(&spec.beta), "must be in [0, 1]")?;
    if spec.shield && (spec.expert.is_none() || spec.student.is_none()) {
        return Err(CoreError::invalid("shield", true, "needs an expert and a student"));
    }
    if let Some(s) = spec.student.filter(|s| s.history_cycles > 0 && spec.expert.is_some()) {
        if s.history_cycles != spec.history_cycles {
            return Err(CoreError::invalid(
                "student.history_cycles",
                s.history_cycles,
                &format!("a student mixed with the expert reads the recorded history: {}", spec.history_cycles),
            ));
        }
        if s.ahead_m != spec.ahead_m {
            return Err(CoreError::invalid(
                "student.ahead_m",
                format!("{:?}", s.ahead_m),
                &format!("a student with history mixed with the expert reads the recorded ahead_m: {:?}", spec.ahead_m),
            ));
        }
    }
    let student = spec.student.map(|p| MlpStudent::new(p, None)).transpose()?;
    let expert = match &spec.expert {
        Some((model, settings)) => Some(ModelPredictive::new(settings.clone(), model.clone(), spec.terrain.clone())?),
        None => None,
    };
    let actions_hz = match (&expert, spec.student) {
        (Some(e), Some(s)) if e.settings().actions_hz != s.actions_hz => {
            return Err(CoreError::invalid(
                "student.actions_hz",
                format!("{:?}", s.actions_hz),
                &format!("must be the expert's actions {:?}", e.settings().actions_hz),
            ))
        }
        (Some(e), _) => e.settings().actions_hz.clone(),
        (None, Some(s)) => s.actions_hz.clone(),
        (None, None) => return Err(CoreError::invalid("student", "None", "a rollout needs an expert or a student")),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    rng.set_stream(spec.stream);
    let mut mixer = Mixer {
        expert,
        student,
        actions_hz,
        beta: spec.beta,
        shield: spec.shield,
        rng,
        observation: Observation::new(spec.ahead_m.clone())?,
        history: History::new(spec.history_cycles)?,
        out: Rollout {
            states: vec![],
            observations: vec![],
            labels: vec![],
            scores: vec![],
            played: vec![],
            shielded: vec![],
            score: EpisodeScore { distance: 0.0, cycles: 0, outcome: None },
            work: Default::default(),
        },
    };
    let opts = SimOptions { sample_rate_hz: None, record_events: false, ..SimOptions::default() };
    let res = play(&mut mixer, spec.plant, spec.terrain, &spec.start, &opts, spec.max_cycles)?;
    let mut out = mixer.out;
    out.score = EpisodeScore::of(&res.outcome);
    out.work = mixer.expert.map(|e| e.work()).unwrap_or_default();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::mlp::MlpLayer;
    use crate::policy::Shielded;

    /// A one-layer network that always plays action `a` of the paper's ten.
    fn constant(a: usize) -> MlpPolicy {
        let actions_hz = crate::learn::PAPER_ACTIONS_HZ.to_vec();
        let n = actions_hz.len();
        MlpPolicy {
            ahead_m: vec![],
            history_cycles: 0,
            input_mean: vec![0.0; 7],
            input_scale: vec![1.0; 7],
            input_clip: None,
            hidden_activation: "relu".into(),
            layers: vec![MlpLayer {
                weights: vec![vec![0.0; 7]; n],
                biases: (0..n).map(|i| if i == a { 1.0 } else { 0.0 }).collect(),
            }],
            actions_hz,
        }
    }

    #[test]
    fn beta_picks_the_expert_or_the_student_and_the_states_are_what_simulate_reaches() {
        let plant = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let student = constant(6); // 2.7 Hz
        let expert = Some((RobotParams::default(), MpcSettings { depth: 2, ..MpcSettings::default() }));
        let spec = |beta: f64, expert: Option<(RobotParams, MpcSettings)>| RolloutSpec {
            plant: &plant,
            terrain: &terrain,
            start: Start::default(),
            max_cycles: 6,
            expert,
            student: Some(&student),
            beta,
            seed: 3,
            stream: 1,
            ahead_m: vec![0.3],
            history_cycles: 0,
            shield: false,
        };
        let alone = rollout(&spec(0.0, None)).unwrap();
        assert!(alone.labels.is_empty() && alone.played.iter().all(|&a| a == 6));
        let mixed = rollout(&spec(0.0, expert.clone())).unwrap();
        // β = 0: the student plays every cycle, the expert only labels.
        assert_eq!((&mixed.played, &mixed.states), (&alone.played, &alone.states));
        assert_eq!(mixed.labels.len(), mixed.states.len());
        // Every label is the controller's rule over the scores recorded with it.
        assert_eq!(mixed.scores.len(), mixed.labels.len());
        for (s, &l) in mixed.scores.iter().zip(&mixed.labels) {
            assert_eq!((s.len(), ActionScore::best(s, 2)), (10, l));
        }
        let led = rollout(&spec(1.0, expert.clone())).unwrap();
        assert_eq!(led.played, led.labels, "β = 1: the expert plays every cycle");
        // Each recorded state is where simulate's cycles before it end.
        let omegas: Vec<f64> = led.played.iter().map(|&a| crate::learn::PAPER_ACTIONS_HZ[a]).collect();
        for k in 1..led.states.len() {
            let sim = crate::simulate(&plant, &terrain, &Start::default(), &omegas[..k], &SimOptions::default());
            assert_eq!(sim.unwrap().final_state, led.states[k], "cycle {k}");
        }
        assert_eq!(led.observations[0].len(), 8);
        let half = rollout(&spec(0.5, expert.clone())).unwrap();
        assert_eq!(half, rollout(&spec(0.5, expert.clone())).unwrap(), "seeded");
        assert!(rollout(&spec(1.5, None)).unwrap_err().to_string().starts_with("beta = 1.5"));
        let mut other = student.clone();
        other.actions_hz[0] = 1.6;
        let s = RolloutSpec { student: Some(&other), ..spec(0.5, expert.clone()) };
        assert!(rollout(&s).unwrap_err().to_string().starts_with("student.actions_hz"));
        let mut remembers = student.clone();
        remembers.history_cycles = 1;
        remembers.input_mean = vec![0.0; 15];
        remembers.input_scale = vec![1.0; 15];
        remembers.layers[0].weights = vec![vec![0.0; 15]; 10];
        let s = RolloutSpec { student: Some(&remembers), ..spec(0.5, expert.clone()) };
        assert!(rollout(&s).unwrap_err().to_string().starts_with("student.history_cycles = 1"));
        let s = RolloutSpec { student: Some(&remembers), history_cycles: 1, ..spec(0.5, expert) };
        assert!(rollout(&s).unwrap_err().to_string().starts_with("student.ahead_m = []"));
    }

    /// A student of one cycle's memory: logit a = a·p − 0.2·a², p the last cycle's frequency,
    /// so it plays round(p / 0.4) (action 0 at the first cycle) and its choice follows whichever
    /// frequency was played last.
    fn follows_the_last() -> MlpPolicy {
        let n = crate::learn::PAPER_ACTIONS_HZ.len();
        let mut student = constant(0);
        student.history_cycles = 1;
        student.input_mean = vec![0.0; 15];
        student.input_scale = vec![1.0; 15];
        student.layers[0].weights =
            (0..n).map(|a| (0..15).map(|j| if j == 14 { a as f64 } else { 0.0 }).collect()).collect();
        student.layers[0].biases = (0..n).map(|a| -0.2 * (a * a) as f64).collect();
        student
    }

    #[test]
    fn a_student_with_history_mixed_with_the_expert_reads_what_was_played() {
        let student = follows_the_last();
        let net = student.network().unwrap();
        let plant = Robot::new(RobotParams::default()).unwrap();
        let spec = RolloutSpec {
            plant: &plant,
            terrain: &Terrain::flat(),
            start: Start::default(),
            max_cycles: 12,
            expert: Some((RobotParams::default(), MpcSettings { depth: 2, ..MpcSettings::default() })),
            student: Some(&student),
            beta: 0.5,
            seed: 5,
            stream: 2,
            ahead_m: vec![],
            history_cycles: 1,
            shield: false,
        };
        let r = rollout(&spec).unwrap();
        assert!(r.played.len() >= 6, "{:?}", r.score);
        // The mixing draws, as the rollout makes them: the expert's action where u < β.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        rng.set_stream(2);
        let (mut overridden, mut own) = (0, 0);
        for (k, obs) in r.observations.iter().enumerate() {
            assert_eq!(obs.len(), 15);
            // The history part is the last cycle's state entries and the frequency played.
            let want: Vec<f64> = match k {
                0 => vec![0.0; 8],
                _ => r.observations[k - 1][..7].iter().copied().chain([PAPER_HZ[r.played[k - 1]]]).collect(),
            };
            assert_eq!(obs[7..], want[..], "cycle {k}");
            let u = (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
            if u < 0.5 {
                assert_eq!(r.played[k], r.labels[k]);
                overridden += usize::from(net.action(obs) != r.labels[k]);
            } else {
                // Where the student played, it played its network on the recorded input.
                assert_eq!(r.played[k], net.action(obs), "cycle {k}");
                own += 1;
            }
        }
        assert!(overridden > 0 && own > 0, "the test must see both: {overridden} overrides, {own} own");
    }

    /// A 20-cycle rollout of `student` from the default start, β = 0, blind.
    fn shielded_spec<'a>(
        plant: &'a Robot,
        terrain: &'a Terrain,
        student: &'a MlpPolicy,
        shield: bool,
        expert: Option<(RobotParams, MpcSettings)>,
    ) -> RolloutSpec<'a> {
        RolloutSpec {
            plant,
            terrain,
            start: Start::default(),
            max_cycles: 20,
            expert,
            student: Some(student),
            beta: 0.0,
            seed: 1,
            stream: 0,
            ahead_m: vec![],
            history_cycles: 0,
            shield,
        }
    }

    #[test]
    fn the_shield_plays_the_least_change_only_where_the_students_action_has_no_way_on() {
        let plant = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let settings = MpcSettings { depth: 2, ..MpcSettings::default() };
        let mut not_the_experts = 0;
        for a in [0, 9] {
            let student = constant(a);
            let expert = Some((RobotParams::default(), settings.clone()));
            let alone = rollout(&shielded_spec(&plant, &terrain, &student, false, None)).unwrap();
            let r = rollout(&shielded_spec(&plant, &terrain, &student, true, expert)).unwrap();
            assert_eq!(r.shielded.len(), r.played.len());
            // At each state a fresh controller of the same settings says whether the student's
            // action survives both lookahead cycles; the shield overrides exactly where it does
            // not, with the nearest action that does.
            for (k, state) in r.states.iter().enumerate() {
                let mut judge =
                    ModelPredictive::new(settings.clone(), RobotParams::default(), terrain.clone()).unwrap();
                let mut ep =
                    crate::sim::Episode::new(&plant, &terrain, Start::default(), SimOptions::default()).unwrap();
                for &b in &r.played[..k] {
                    ep.advance(PAPER_HZ[b]).unwrap();
                }
                assert_eq!(ep.state(), state, "cycle {k}: the recorded state is the replayed one");
                let label = judge.decide(k, state).unwrap();
                assert_eq!(label, r.labels[k], "cycle {k}");
                let way_on = label == a || judge.survives(a).unwrap() == 2;
                assert_eq!(r.shielded[k], !way_on, "action {a}, cycle {k}");
                let mut safe: Vec<usize> = (0..10).filter(|&b| judge.survives(b).unwrap() == 2).collect();
                safe.sort_by_key(|&b| (b.abs_diff(a), b));
                let want = if way_on { a } else { safe.first().copied().unwrap_or(label) };
                assert_eq!(r.played[k], want, "action {a}, cycle {k}");
                not_the_experts += usize::from(r.shielded[k] && want != label);
            }
            assert!(r.shielded.iter().any(|&s| s), "action {a}: the case must need the shield");
            assert!(r.score.cycles > alone.score.cycles, "action {a}: {:?} against {:?}", r.score, alone.score);
        }
        assert!(not_the_experts > 0, "the case must see a least change that is not the expert's choice");
        let student = constant(0);
        let bad = rollout(&shielded_spec(&plant, &terrain, &student, true, None)).unwrap_err();
        assert!(bad.to_string().starts_with("shield = true"), "{bad}");
    }

    #[test]
    fn a_shielded_policy_plays_what_the_rollouts_shield_plays_for_fewer_lookahead_cycles() {
        let plant = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.02).unwrap();
        let cases = [(constant(0), 2), (constant(9), 2), (constant(0), 3), (constant(9), 3), (follows_the_last(), 3)];
        for (i, (student, depth)) in cases.iter().enumerate() {
            let settings = MpcSettings { depth: *depth, ..MpcSettings::default() };
            let expert = Some((RobotParams::default(), settings.clone()));
            let spec = RolloutSpec {
                history_cycles: student.history_cycles,
                ..shielded_spec(&plant, &terrain, student, true, expert)
            };
            let r = rollout(&spec).unwrap();
            let mpc = ModelPredictive::new(settings, RobotParams::default(), terrain.clone()).unwrap();
            let mut shielded = Shielded::new(Box::new(MlpStudent::new(student, None).unwrap()), mpc);
            let res = play(&mut shielded, &plant, &terrain, &Start::default(), &SimOptions::default(), 20).unwrap();
            let played: Vec<usize> =
                res.cycles.iter().map(|c| PAPER_HZ.iter().position(|&h| h == c.omega_hz).unwrap()).collect();
            assert_eq!(played, r.played, "case {i}");
            let over: Vec<usize> = (0..r.shielded.len()).filter(|&k| r.shielded[k]).collect();
            assert!(!over.is_empty(), "case {i}: the case must need the shield");
            assert_eq!(shielded.overridden(), over, "case {i}");
            // Judging the student's action is cheaper than the expert's decision it replaces.
            let record = shielded.record();
            assert_eq!(record.controller.decisions, played.len() as u64, "case {i}");
            let sum: u64 = record.controller.per_decision.iter().map(|w| w.cycles_simulated).sum();
            assert_eq!(sum, shielded.work().cycles_simulated, "case {i}");
            assert!(sum < r.work.cycles_simulated, "case {i}: {sum} against {}", r.work.cycles_simulated);
            // A second episode starts afresh and plays the same.
            let again = play(&mut shielded, &plant, &terrain, &Start::default(), &SimOptions::default(), 20).unwrap();
            assert_eq!(again, res, "case {i}");
        }
        // A frequency the controller cannot play is refused naming the shield.
        let mpc = ModelPredictive::new(MpcSettings::default(), RobotParams::default(), terrain.clone()).unwrap();
        let mut odd = Shielded::new(Box::new(crate::policy::OpenLoop::new(vec![2.65; 5]).unwrap()), mpc);
        let e = play(&mut odd, &plant, &terrain, &Start::default(), &SimOptions::default(), 5).unwrap_err();
        assert!(e.to_string().starts_with("shield = 2.65 Hz"), "{e}");
    }

    const PAPER_HZ: [f64; 10] = crate::learn::PAPER_ACTIONS_HZ;
}
