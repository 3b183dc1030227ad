//! Which run of a campaign file a reader takes: `FILE` or `FILE#RUN`, and the one selection rule.

use crate::error::CoreError;

/// A campaign file and the run picked in it, as every reader of campaigns names them:
/// `FILE` (the campaign's best run) or `FILE#RUN` (the run with index RUN).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolicySpec {
    /// The campaign file's path, as given.
    pub file: String,
    /// The run index after `#`, if any.
    pub run: Option<usize>,
}

impl PolicySpec {
    /// Parses `FILE` or `FILE#RUN` (the last `#` splits); a `#` not followed by digits is an
    /// error naming what follows it.
    pub fn parse(spec: &str) -> Result<Self, CoreError> {
        match spec.rsplit_once('#') {
            Some((file, run)) => match run.parse::<usize>() {
                Ok(i) if run.bytes().all(|b| b.is_ascii_digit()) => {
                    Ok(PolicySpec { file: file.to_string(), run: Some(i) })
                }
                _ => Err(CoreError::invalid("run", format!("{run:?}"), "after # comes a run index (0, 1, …)")),
            },
            None => Ok(PolicySpec { file: spec.to_string(), run: None }),
        }
    }
}

/// The one rule every reader of a campaign uses to pick a run: the list position of run index
/// `requested` among `runs` (the run indices in the file's order), or, when none is requested,
/// of the campaign's best run `best_run` (the summary's). A partial campaign holding runs
/// [0, 4] has no run 1, and `#4` is its second entry.
pub fn select_run(runs: &[usize], best_run: Option<usize>, requested: Option<usize>) -> Result<usize, CoreError> {
    let wanted = match (requested, best_run) {
        (Some(i), _) => i,
        (None, Some(b)) => b,
        (None, None) => return Err(CoreError::invalid("runs", runs.len(), "the campaign has no finished run")),
    };
    runs.iter().position(|&r| r == wanted).ok_or_else(|| {
        let held: Vec<String> = runs.iter().take(10).map(|r| r.to_string()).collect();
        let more = if runs.len() > 10 { ", …" } else { "" };
        CoreError::invalid("run", wanted, &format!("is not among the finished runs ({}{more})", held.join(", ")))
    })
}
