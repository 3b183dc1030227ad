//! The core's errors: [`CoreError`], which every fallible call returns, and the learners'
//! [`LearnError`] it wraps. Bad input names the field and the value.

use crate::ode::OdeError;

/// Everything the core can refuse or fail at.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    /// A TOML or JSON document could not be read as the expected structure.
    #[error("{what}: {message}")]
    Parse {
        /// What was being read (`robot`, `terrain`, `learner`, …).
        what: String,
        /// The parser's message, which names the key and its line.
        message: String,
    },
    /// A value is out of range.
    #[error("{field} = {value}: {requirement}")]
    Invalid {
        /// The field, as the user writes it (`knee.flex_stop_deg`, `step 2: x`, `--omega`).
        field: String,
        /// The value given.
        value: String,
        /// What the value must satisfy.
        requirement: String,
    },
    /// The learner refused its configuration or an episode.
    #[error("learner: {0}")]
    Learn(#[from] LearnError),
    /// The integrator failed (step-size underflow, non-finite state, too many steps).
    #[error("numerical failure: {0}")]
    Numerical(#[from] OdeError),
    /// Events fired again and again at one instant (more than `restarts` restarts of the
    /// integrator without time advancing): the run cannot get past `t`.
    #[error("events chatter at t = {t} s (more than {restarts} restarts at one instant), state {state:?}")]
    Chattering {
        /// Time, s.
        t: f64,
        /// The most restarts allowed at one instant.
        restarts: u32,
        /// State `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` there (m, rad, m/s, rad/s): the
        /// [`crate::dynamics::DIM`] entries, written out so that errors depend on no model.
        state: [f64; 8],
    },
    /// A request whose result would not fit in memory (or take far too long): refused up front.
    #[error("{what}: {size} is above the limit of {limit}")]
    TooLarge {
        /// What was asked for (`trajectory`, `return map`, …) and the input that sets its size.
        what: String,
        /// The estimated size, with its unit (`3.7e9 samples (about 2.6e12 bytes)`).
        size: String,
        /// The limit, with its unit.
        limit: String,
    },
}

/// Why a learner refused its configuration, a Q matrix or an episode ([`crate::learn`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearnError {
    /// A [`crate::learn::LearnerConfig`] field is out of range.
    #[error("learner config: {field} = {value} is invalid: expected {requirement}")]
    Config {
        /// The field, with an index for list entries (e.g. `actions_hz[3]`).
        field: String,
        /// The offending value as written.
        value: String,
        /// The accepted range.
        requirement: &'static str,
    },
    /// A Q matrix handed to [`crate::learn::Learner::from_q`] has the wrong number of entries.
    #[error("Q matrix has {len} entries, expected max_cycles × n_actions = {max_cycles} × {n_actions}")]
    QShape {
        /// Entries supplied.
        len: usize,
        /// Rows expected.
        max_cycles: usize,
        /// Columns expected.
        n_actions: usize,
    },
    /// A Q matrix handed to [`crate::learn::Learner::from_q`] holds a non-finite entry.
    #[error("Q matrix: entry (step {step}, action {action}) = {value} is not finite")]
    QNotFinite {
        /// Row, 0-based (leg step N = step + 1).
        step: usize,
        /// Column.
        action: usize,
        /// The entry.
        value: f64,
    },
    /// The episode executed more leg steps than Q has rows.
    #[error(
        "episode: steps_completed = {steps_completed} with failed = {failed} executes more leg \
         steps than max_cycles = {max_cycles}"
    )]
    TooManySteps {
        /// As reported.
        steps_completed: usize,
        /// As reported.
        failed: bool,
        /// Rows of Q.
        max_cycles: usize,
    },
    /// The episode lists fewer actions than it executed leg steps.
    #[error("episode: actions has {len} entries but {executed} leg steps were executed")]
    MissingActions {
        /// Length of `actions`.
        len: usize,
        /// Executed leg steps.
        executed: usize,
    },
    /// An executed action index is not a column of Q.
    #[error("episode: actions[{step}] = {index} is not below n_actions = {n_actions}")]
    ActionOutOfRange {
        /// Leg step, 0-based.
        step: usize,
        /// The index given.
        index: usize,
        /// Columns of Q.
        n_actions: usize,
    },
    /// A transition names a row Q does not have.
    #[error("episode: transition {step} names row {row}, but Q has {rows} rows")]
    RowOutOfRange {
        /// Transition index.
        step: usize,
        /// The row given.
        row: usize,
        /// Rows of Q.
        rows: usize,
    },
    /// The episode's distance is NaN or infinite.
    #[error("episode: distance_m = {0} is not finite")]
    DistanceNotFinite(f64),
    /// Eq. 8 would overflow an entry of Q; Q is left unchanged.
    #[error("update would set Q entry (step {step}, action {action}) to {value}, which is not finite")]
    NonFiniteUpdate {
        /// Row, 0-based.
        step: usize,
        /// Column.
        action: usize,
        /// The overflowing result.
        value: f64,
    },
}

impl CoreError {
    /// A parse error of document `what`.
    pub fn parse(what: &str, err: impl std::fmt::Display) -> Self {
        CoreError::Parse { what: what.into(), message: err.to_string().trim_end().to_string() }
    }

    /// A TOML document `what` that does not parse, in one line: the line and column of the
    /// fault (1-based), the text of that line (so the key is named), and the parser's message.
    pub fn toml(what: &str, text: &str, err: &toml::de::Error) -> Self {
        let at = err.span().map(|span| {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            let source: String = text.lines().nth(line - 1).unwrap_or_default().trim().chars().take(60).collect();
            format!("line {line}, column {column} (`{source}`): ")
        });
        let message = err.message().split_whitespace().collect::<Vec<_>>().join(" ");
        CoreError::Parse { what: what.into(), message: format!("{}{message}", at.unwrap_or_default()) }
    }

    /// An out-of-range value.
    pub fn invalid(field: &str, value: impl std::fmt::Display, requirement: &str) -> Self {
        CoreError::Invalid { field: field.into(), value: value.to_string(), requirement: requirement.into() }
    }
}

/// Parses TOML text `what` into `T`; a fault is one line naming its line and column.
pub fn parse_toml<T: serde::de::DeserializeOwned>(what: &str, text: &str) -> Result<T, CoreError> {
    toml::from_str(text).map_err(|e| CoreError::toml(what, text, &e))
}

/// A number as messages print it: plain in the usual ranges, in exponent form when very large or
/// very small, so that 1e300 is not 301 digits.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if a.is_finite() && a != 0.0 && !(1e-6..1e9).contains(&a) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// Fails with [`CoreError::Invalid`] unless `value` is finite and `ok` holds.
pub(crate) fn check(field: &str, value: f64, ok: bool, requirement: &str) -> Result<(), CoreError> {
    if !value.is_finite() {
        return Err(CoreError::invalid(field, value, "must be a finite number"));
    }
    if !ok {
        return Err(CoreError::invalid(field, num(value), requirement));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_and_small_numbers_print_in_exponent_form() {
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(-2.5e-9), "-2.5e-9");
        assert_eq!(num(0.58), "0.58");
        assert_eq!(num(-0.1), "-0.1");
        assert_eq!(num(0.0), "0");
    }

    #[test]
    fn toml_faults_are_one_line_with_their_position() {
        let e = parse_toml::<crate::params::RobotParams>("robot", "[mass]\nmb = 0.6\ncolour = 1\n").unwrap_err();
        let msg = e.to_string();
        assert!(!msg.contains('\n'), "{msg}");
        assert!(msg.starts_with("robot: line 3, column 1 (`colour = 1`): "), "{msg}");
        assert!(msg.contains("colour"), "{msg}");
    }
}
