//! What an episode is scored by: the one record every document keeps of a played episode (a
//! feedback campaign's greedy play, a policy file's replay, the studies' episodes).

use serde::{Deserialize, Serialize};

use crate::sim::{Outcome, Status};

/// An episode's score: how far it got, in leg cycles and metres, and (where the document keeps
/// it) how it ended. A campaign's `greedy` and a policy file's `replay` keep all three; the
/// generalisation and robustness studies' per-episode records keep `distance` and `cycles`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeScore {
    /// Distance travelled, m (hip x at the end minus at the start).
    pub distance: f64,
    /// Leg cycles completed without failure (`steps` in files before `hopper.campaign/5`,
    /// `hopper.linear/3`, `hopper.mlp/3`, `hopper.generalization/5` and `hopper.robustness/2`,
    /// still read).
    #[serde(alias = "steps")]
    pub cycles: usize,
    /// `completed` or the failure that ended it; `None` (not written) in the studies'
    /// per-episode records.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome: Option<Status>,
}

impl EpisodeScore {
    /// The score of an episode that ended with `outcome`, how it ended included.
    pub fn of(outcome: &Outcome) -> Self {
        EpisodeScore { distance: outcome.distance, cycles: outcome.cycles_completed, outcome: Some(outcome.status) }
    }

    /// The score of an episode that ended with `outcome`, without how it ended (the studies'
    /// per-episode records).
    pub fn reached(outcome: &Outcome) -> Self {
        EpisodeScore { distance: outcome.distance, cycles: outcome.cycles_completed, outcome: None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_score_reads_its_older_key_and_writes_cycles_with_its_outcome_only_when_kept() {
        let old: EpisodeScore = serde_json::from_str(r#"{"distance":1.5,"steps":9,"outcome":"completed"}"#).unwrap();
        assert_eq!(old, EpisodeScore { distance: 1.5, cycles: 9, outcome: Some(Status::Completed) });
        assert_eq!(serde_json::to_string(&old).unwrap(), r#"{"distance":1.5,"cycles":9,"outcome":"completed"}"#);
        let bare = EpisodeScore { outcome: None, ..old };
        assert_eq!(serde_json::to_string(&bare).unwrap(), r#"{"distance":1.5,"cycles":9}"#);
        let read: EpisodeScore = serde_json::from_str(r#"{"steps":9,"distance":1.5}"#).unwrap();
        assert_eq!(read, bare);
    }
}
