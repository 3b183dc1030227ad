//! The paper's policy: one frequency per motor cycle, fixed before the run (an open-loop
//! campaign's best episode, a `--omegas` list).

use super::load::{Loaded, Recorded};
use super::{Policy, View};
use crate::campaign::CampaignDoc;
use crate::error::CoreError;
use crate::sim::check_policy;

/// A fixed frequency list, Hz, one per cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoop {
    omegas: Vec<f64>,
}

impl OpenLoop {
    /// The policy playing `omegas` (Hz) in turn: at least one, each in (0, 100] Hz
    /// ([`check_policy`]).
    pub fn new(omegas: Vec<f64>) -> Result<Self, CoreError> {
        check_policy(&omegas)?;
        Ok(OpenLoop { omegas })
    }
}

impl Policy for OpenLoop {
    fn decide(&mut self, view: &View<'_>) -> Result<f64, CoreError> {
        self.omegas.get(view.cycle).copied().ok_or_else(|| {
            CoreError::invalid("cycle", view.cycle, &format!("the policy has {} frequencies", self.omegas.len()))
        })
    }

    fn max_cycles(&self) -> Option<usize> {
        Some(self.omegas.len())
    }

    fn frequencies(&self) -> Option<&[f64]> {
        Some(&self.omegas)
    }
}

/// An open-loop campaign's policy: the best episode of run `run`, or of the campaign's best run
/// ([`CampaignDoc::best_policy`]).
pub(super) fn from_campaign(doc: CampaignDoc, run: Option<usize>) -> Result<Loaded, CoreError> {
    let (index, best) = doc.best_policy(run)?;
    let (distance, policy) = (best.distance, OpenLoop::new(best.policy.clone())?);
    Ok(Loaded {
        kind: "open_loop",
        policy: Box::new(policy),
        run: Some(index),
        recorded: Recorded::of_campaign(doc, Some(distance)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::RobotParams;
    use crate::sim::{Robot, SimOptions, Start};
    use crate::terrain::Terrain;

    #[test]
    fn it_plays_its_list_as_simulate_does_and_is_open_loop() {
        let robot = Robot::new(RobotParams::default()).unwrap();
        let terrain = Terrain::three_steps(0.01).unwrap();
        let omegas = vec![2.5, 2.7, 2.9, 3.1, 2.7, 2.5];
        let mut p = OpenLoop::new(omegas.clone()).unwrap();
        assert!(p.is_open_loop());
        assert_eq!(p.frequencies(), Some(&omegas[..]));
        let start = Start::default();
        let played = super::super::play(&mut p, &robot, &terrain, &start, &SimOptions::default(), usize::MAX).unwrap();
        assert_eq!(played, crate::simulate(&robot, &terrain, &start, &omegas, &SimOptions::default()).unwrap());
        assert!(OpenLoop::new(vec![]).unwrap_err().to_string().contains("omegas = []"));
        assert!(OpenLoop::new(vec![2.0, 0.0]).unwrap_err().to_string().contains("omega[2] = 0"));
    }
}
