//! The `hopper` binary: the command line of the `hopper_cli` library.

use std::process::ExitCode;

fn main() -> ExitCode {
    // run_from's statuses are 0..=255 (clap's and the CLI's own).
    ExitCode::from(u8::try_from(hopper_cli::run_from(std::env::args_os())).unwrap_or(1))
}
