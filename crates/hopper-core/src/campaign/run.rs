//! The runners: one learning run of a campaign, open-loop or feedback, from its own streams.

use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{BestEpisode, CampaignConfig, PolicyKind, PrefixCache, RunResult, SharedPrefixes};
use crate::error::CoreError;
use crate::learn::feedback::{run_feedback_episode, FeedbackLearner};
use crate::learn::{EpisodeResult, Learner};
use crate::score::EpisodeScore;
use crate::sim::{simulate, Outcome, Robot, SimOptions, Start, Status};
use crate::terrain::Terrain;

/// The stream offset of the terrain draws: run `i` draws its episodes' terrains from stream
/// `TERRAIN_STREAM + i` (run streams are below 10⁶, so the two never meet).
pub const TERRAIN_STREAM: u64 = 1 << 63;

/// The random stream of run `index` of a campaign seeded `seed`.
pub fn run_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// One episode's policy run on the robot: its result for the learner, its duration (s).
pub fn run_episode(
    robot: &Robot,
    terrain: &Terrain,
    start: &Start,
    actions_hz: &[f64],
    actions: &[usize],
) -> Result<(EpisodeResult, f64, Status), CoreError> {
    let omegas: Vec<f64> = actions.iter().map(|&a| actions_hz[a]).collect();
    let res = simulate(robot, terrain, start, &omegas, &SimOptions::default())?;
    Ok(episode_result(actions, res.outcome))
}

/// What the learner is told of an episode that played `actions`, with its duration (s) and status.
pub(super) fn episode_result(actions: &[usize], o: Outcome) -> (EpisodeResult, f64, Status) {
    let episode = EpisodeResult {
        actions: actions.to_vec(),
        steps_completed: o.cycles_completed,
        failed: o.status != Status::Completed,
        distance_m: o.distance,
    };
    (episode, o.duration, o.status)
}

/// The terrain stream of run `index` of a campaign seeded `seed` (see [`crate::campaign`]).
pub fn terrain_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(TERRAIN_STREAM + index as u64);
    rng
}

/// Per-episode terrain choice of one run: always terrain 0 when there is one.
struct TerrainDraw {
    rng: Option<ChaCha8Rng>,
    n: usize,
    drawn: Vec<usize>,
}

impl TerrainDraw {
    fn new(config: &CampaignConfig, index: usize) -> Self {
        let n = 1 + config.extra_terrains.len();
        TerrainDraw { rng: (n > 1).then(|| terrain_rng(config.seed, index)), n, drawn: vec![] }
    }

    fn next(&mut self) -> usize {
        match &mut self.rng {
            None => 0,
            Some(rng) => {
                let i = (rng.next_u64() % self.n as u64) as usize;
                self.drawn.push(i);
                i
            }
        }
    }
}

fn terrain_at(config: &CampaignConfig, i: usize) -> &Terrain {
    if i == 0 {
        &config.terrain
    } else {
        &config.extra_terrains[i - 1]
    }
}

/// Runs learning run `index` of `config` (open-loop or feedback, as `config.policy` says).
/// `on_episode` is told after every episode; when `cancelled` turns true the run stops and
/// returns `Ok(None)`. [`SharedPrefixes::run_one`] gives the same result, faster when several
/// runs of one campaign share it.
pub fn run_one(
    config: &CampaignConfig,
    index: usize,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    run_one_with(config, index, None, on_episode, cancelled)
}

pub(super) fn run_one_with<'a>(
    config: &'a CampaignConfig,
    index: usize,
    shared: Option<&SharedPrefixes<'a>>,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    let run = match config.policy {
        PolicyKind::OpenLoop => run_open_loop(config, index, shared, on_episode, cancelled)?,
        PolicyKind::Feedback => run_feedback(config, index, on_episode, cancelled)?,
    };
    Ok(run.map(|mut r| {
        r.digest = r.compute_digest();
        r
    }))
}

/// Per-episode records of one run, and its best episode so far.
struct Records {
    distance: Vec<f64>,
    cycles: Vec<usize>,
    outcome: Vec<Status>,
    actions: Vec<Vec<u8>>,
    best: Option<BestEpisode>,
}

impl Records {
    fn new(n: usize) -> Self {
        Records {
            distance: Vec::with_capacity(n),
            cycles: Vec::with_capacity(n),
            outcome: Vec::with_capacity(n),
            actions: Vec::with_capacity(n),
            best: None,
        }
    }

    /// Records episode `e`: its executed action indices, distance, cycles, duration and status.
    fn push(&mut self, e: usize, hz: &[f64], executed: &[usize], ep: (f64, usize, f64), status: Status) {
        let (distance, cycles, duration) = ep;
        if self.best.as_ref().is_none_or(|b| distance > b.distance) {
            self.best = Some(BestEpisode {
                episode: e,
                distance,
                cycles,
                speed: if duration > 0.0 { distance / duration } else { 0.0 },
                policy: executed.iter().map(|&a| hz[a]).collect(),
            });
        }
        self.distance.push(distance);
        self.cycles.push(cycles);
        self.outcome.push(status);
        // Action indices fit a byte: validation caps the action list well below 256.
        self.actions.push(executed.iter().map(|&a| a as u8).collect());
    }

    fn finish(self, index: usize, q: &[f64], n_actions: usize, draw: TerrainDraw) -> RunResult {
        RunResult {
            run: index,
            distance: self.distance,
            cycles: self.cycles,
            outcome: self.outcome,
            actions: self.actions,
            best: self.best.expect("at least one episode ran"),
            q: q.chunks(n_actions).map(|r| r.to_vec()).collect(),
            terrain_index: draw.drawn,
            greedy: None,
            digest: String::new(),
        }
    }
}

fn run_open_loop<'a>(
    config: &'a CampaignConfig,
    index: usize,
    shared: Option<&SharedPrefixes<'a>>,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    let mut cache = match shared {
        Some(s) => PrefixCache::with_shared(s),
        None => PrefixCache::new(std::sync::Arc::new(Robot::new(config.robot.clone())?), config.start),
    };
    let mut learner = Learner::new(config.learner.clone())?;
    let mut rng = run_rng(config.seed, index);
    let mut draw = TerrainDraw::new(config, index);
    let hz = &config.learner.actions_hz;
    let mut rec = Records::new(config.episodes);
    for e in 0..config.episodes {
        if cancelled() {
            return Ok(None);
        }
        let policy = learner.propose(&mut rng);
        let terrain_index = draw.next();
        let terrain = terrain_at(config, terrain_index);
        let played = match config.episode_robot(index, e)? {
            // A robot of its own: no prefix is shared with another episode.
            Some(robot) => Some(run_episode(&robot, terrain, &config.start, hz, &policy)?),
            None => cache.run_episode(terrain_index, terrain, hz, &policy, cancelled)?,
        };
        let Some((ep, duration, status)) = played else {
            return Ok(None);
        };
        let executed = (ep.steps_completed + usize::from(ep.failed)).min(policy.len());
        rec.push(e, hz, &policy[..executed], (ep.distance_m, ep.steps_completed, duration), status);
        learner.update(&ep)?;
        on_episode();
    }
    Ok(Some(rec.finish(index, learner.q(), hz.len(), draw)))
}

fn run_feedback(
    config: &CampaignConfig,
    index: usize,
    on_episode: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Option<RunResult>, CoreError> {
    let robot = Robot::new(config.robot.clone())?;
    let mut learner = FeedbackLearner::new(config.learner.clone())?;
    let mut rng = run_rng(config.seed, index);
    let mut draw = TerrainDraw::new(config, index);
    let hz = &config.learner.actions_hz;
    let opts = SimOptions::default();
    let mut rec = Records::new(config.episodes);
    for e in 0..config.episodes {
        if cancelled() {
            return Ok(None);
        }
        let terrain = terrain_at(config, draw.next());
        let choose = |s| learner.choose(s, &mut rng);
        let drawn = config.episode_robot(index, e)?;
        let Some((ep, res)) = run_feedback_episode(
            drawn.as_ref().unwrap_or(&robot),
            terrain,
            &config.start,
            &opts,
            learner.discretiser(),
            &config.learner,
            choose,
            cancelled,
        )?
        else {
            return Ok(None);
        };
        let o = &res.outcome;
        rec.push(e, hz, &ep.actions, (o.distance, o.cycles_completed, o.duration), o.status);
        learner.update(&ep)?;
        on_episode();
    }
    let Some(greedy) = crate::policy::play_cancellable(
        &mut crate::policy::Greedy::new(&learner),
        &robot,
        &config.terrain,
        &config.start,
        &opts,
        usize::MAX,
        cancelled,
    )?
    else {
        return Ok(None);
    };
    let greedy = greedy.outcome;
    let mut run = rec.finish(index, learner.q(), hz.len(), draw);
    run.greedy = Some(EpisodeScore::of(&greedy));
    Ok(Some(run))
}
