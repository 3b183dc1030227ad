//! The core's one error type: bad input names the field and the value.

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
    Learn(#[from] crate::learn::LearnError),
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
        /// State `[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` there (m, rad, m/s, rad/s).
        state: [f64; crate::dynamics::DIM],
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
