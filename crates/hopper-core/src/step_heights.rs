//! The step-heights study of the paper's Fig. 7/8 on the scorecard's pattern: [`Plan::new`]
//! makes one open-loop campaign on the three-step course of each height and lists their
//! learning runs as tasks, [`Runner::run_task`] runs one, and [`Plan::assemble`] writes the
//! `hopper.study/4` document ([`StudyDoc`]) from the results in task order. The shells only
//! map the tasks over their pool, so the document is the same bytes for any schedule.

use crate::campaign::{CampaignConfig, RunResult, SharedPrefixes};
use crate::error::CoreError;
use crate::report::StudyDoc;
use crate::terrain::Terrain;

/// One learning task: run `run` of the campaign on the course of height `height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Task {
    /// Index into the study's heights (and campaigns).
    pub height: usize,
    /// Run index within that campaign.
    pub run: usize,
}

/// A study made ready: one checked campaign per height and the learning tasks.
#[derive(Debug, Clone)]
pub struct Plan {
    heights: Vec<f64>,
    campaigns: Vec<CampaignConfig>,
    tasks: Vec<Task>,
}

impl Plan {
    /// The study of `heights` (m, negative: down-steps; at least one, each within ±0.2 m):
    /// for each, the campaign `base` (robot, learner, runs, episodes, seed, start, robot
    /// distribution) on the three steps of that height ([`Terrain::three_steps`]: edges at 0.6,
    /// 1.2 and 1.8 m) in place of its terrains, checked. Errors name the field: `heights`,
    /// `height` (a course), `policy` (the study learns open-loop policies), a campaign's field,
    /// or the study's size.
    pub fn new(heights: &[f64], base: &CampaignConfig) -> Result<Self, CoreError> {
        if heights.is_empty() {
            return Err(CoreError::invalid("heights", "[]", "needs at least one height"));
        }
        if !base.policy.is_open_loop() {
            return Err(CoreError::invalid("policy", "feedback", "the step-heights study learns open-loop policies"));
        }
        let campaigns = heights
            .iter()
            .map(|&h| {
                let mut c = base.clone();
                c.terrain = Terrain::three_steps(h)?;
                c.extra_terrains = vec![];
                c.validate()?;
                Ok(c)
            })
            .collect::<Result<Vec<_>, CoreError>>()?;
        let episodes = campaigns.len() as f64 * base.runs as f64 * base.episodes as f64;
        let bytes_each = crate::limits::episode_bytes(base.learner.max_cycles);
        crate::limits::check_memory("study", episodes, "episodes", bytes_each)?;
        let tasks =
            (0..campaigns.len()).flat_map(|height| (0..base.runs).map(move |run| Task { height, run })).collect();
        Ok(Plan { heights: heights.to_vec(), campaigns, tasks })
    }

    /// The step heights, m, in the order asked.
    pub fn heights(&self) -> &[f64] {
        &self.heights
    }

    /// One campaign per height, in the same order.
    pub fn campaigns(&self) -> &[CampaignConfig] {
        &self.campaigns
    }

    /// Every learning run of every height, height by height.
    pub fn tasks(&self) -> &[Task] {
        &self.tasks
    }

    /// Episodes the tasks simulate, for a progress bar.
    pub fn episodes(&self) -> u64 {
        (self.tasks.len() * self.campaigns[0].episodes) as u64
    }

    /// The tasks' runner: each campaign's shared cycle-boundary states (the runs of one
    /// campaign share them: the same results, less work).
    pub fn runner(&self) -> Result<Runner<'_>, CoreError> {
        let prefixes = self.campaigns.iter().map(SharedPrefixes::new).collect::<Result<_, _>>()?;
        Ok(Runner { prefixes })
    }

    /// The `hopper.study/4` document of the tasks' `runs`, one per task in [`Plan::tasks`]'s
    /// order.
    pub fn assemble(&self, runs: Vec<RunResult>) -> Result<StudyDoc, CoreError> {
        if runs.len() != self.tasks.len() {
            return Err(CoreError::invalid("runs", runs.len(), "one per task"));
        }
        let mut by_height: Vec<Vec<RunResult>> = vec![vec![]; self.campaigns.len()];
        for (task, run) in self.tasks.iter().zip(runs) {
            by_height[task.height].push(run);
        }
        StudyDoc::step_heights(&self.heights, &self.campaigns, &by_height)
    }
}

/// Runs a [`Plan`]'s tasks, one at a time, on any thread.
pub struct Runner<'a> {
    prefixes: Vec<SharedPrefixes<'a>>,
}

impl Runner<'_> {
    /// Runs `task`, calling `tick` after each episode; `Ok(None)` when `cancelled` stopped it.
    pub fn run_task(
        &self,
        task: &Task,
        tick: &(dyn Fn() + Sync),
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<Option<RunResult>, CoreError> {
        self.prefixes[task.height].run_one(task.run, tick, cancelled)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::PolicyKind;
    use crate::learn::LearnerConfig;
    use crate::params::RobotParams;

    fn base(runs: usize, episodes: usize) -> CampaignConfig {
        let robot = RobotParams::preset(crate::params::DEFAULT_PRESET).unwrap();
        let learner = LearnerConfig { max_cycles: 8, ..LearnerConfig::default() };
        CampaignConfig::new(robot, Terrain::flat(), learner, runs, episodes)
    }

    #[test]
    fn a_height_is_its_three_step_campaign_whatever_the_task_order() {
        let heights = [-0.02, 0.03];
        let plan = Plan::new(&heights, &base(2, 2)).unwrap();
        assert_eq!(plan.tasks().len(), 4);
        assert_eq!(plan.episodes(), 8);
        let runner = plan.runner().unwrap();
        let run = |t: &Task| runner.run_task(t, &|| {}, &|| false).unwrap().unwrap();
        let forward: Vec<RunResult> = plan.tasks().iter().map(run).collect();
        // Run in reverse, as another schedule might: the same runs, and the same document.
        let mut backward: Vec<RunResult> = plan.tasks().iter().rev().map(run).collect();
        backward.reverse();
        assert_eq!(forward, backward);
        let doc = plan.assemble(forward.clone()).unwrap();
        assert_eq!(doc.heights.len(), 2);
        for (row, &h) in doc.heights.iter().zip(&heights) {
            assert_eq!(row.height, h);
            assert_eq!(row.terrain, Terrain::three_steps(h).unwrap());
        }
        // Each height's runs are those of its own campaign, run alone.
        for (c, task) in [(0, 1), (1, 3)] {
            let alone = SharedPrefixes::new(&plan.campaigns()[c]).unwrap();
            assert_eq!(forward[task], alone.run_one(1, &|| {}, &|| false).unwrap().unwrap());
        }
        assert_eq!(doc.heights[1].best.distance_max, forward[2].best.distance.max(forward[3].best.distance));
        assert!(plan.assemble(forward[..3].to_vec()).is_err());
    }

    #[test]
    fn a_bad_study_names_its_field() {
        let err = |heights: &[f64], c: &CampaignConfig| Plan::new(heights, c).unwrap_err().to_string();
        assert!(err(&[], &base(1, 1)).starts_with("heights"), "{}", err(&[], &base(1, 1)));
        assert!(err(&[0.01, 0.5], &base(1, 1)).starts_with("height = 0.5"), "{}", err(&[0.01, 0.5], &base(1, 1)));
        let feedback = base(1, 1).with_policy(PolicyKind::Feedback);
        assert!(err(&[0.01], &feedback).starts_with("policy"), "{}", err(&[0.01], &feedback));
        assert!(err(&[0.01], &base(0, 1)).starts_with("runs"), "{}", err(&[0.01], &base(0, 1)));
    }
}
