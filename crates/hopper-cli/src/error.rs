//! CLI failures and their exit codes.

use std::fmt;

/// A failure with the exit code it maps to: 2 for bad input (flags, files, values), 1 for a run
/// that could not finish, 130 for an interrupt.
#[derive(Debug)]
pub struct CliError {
    /// Process exit code.
    pub code: u8,
    /// One line naming what is wrong.
    pub message: String,
}

impl CliError {
    /// Bad input: exit code 2.
    pub fn input(message: impl fmt::Display) -> Self {
        CliError { code: 2, message: message.to_string() }
    }

    /// A run that failed: exit code 1.
    pub fn runtime(message: impl fmt::Display) -> Self {
        CliError { code: 1, message: message.to_string() }
    }
}

impl From<hopper_core::CoreError> for CliError {
    fn from(e: hopper_core::CoreError) -> Self {
        match e {
            hopper_core::CoreError::Numerical(_) | hopper_core::CoreError::Chattering { .. } => CliError::runtime(e),
            _ => CliError::input(e),
        }
    }
}

impl From<hopper_host::HostError> for CliError {
    fn from(e: hopper_host::HostError) -> Self {
        match e {
            hopper_host::HostError::Core(e) => e.into(),
            hopper_host::HostError::Panicked(m) => CliError::runtime(format!("internal error (please report it): {m}")),
            e => CliError::runtime(e),
        }
    }
}

/// Result of a CLI step.
pub type CliResult<T> = Result<T, CliError>;
