//! `hopper`: simulate, analyse and optimise Iida & Tedrake's compliant one-legged hopper.
//!
//! A thin shell: it parses flags and files, calls `hopper-core`, and writes JSON. The command
//! line is this library's [`run_from`], so the cargo-built `hopper` binary and the `hopper`
//! console script of the Python wheel (`hopper._hopper._cli_main`) run the same code.

mod analysis;
mod error;
mod generalization;
mod io;
mod optimize;
mod ranges;
mod robustness;
mod runner;
mod scorecard;
mod shell;
mod simulate;
mod study;
mod terrain;
mod terrains;

use std::ffi::OsString;
use std::io::Write;

use clap::{Parser, Subcommand};

use error::CliResult;

/// Simulate, analyse and optimise the compliant one-legged hopper of Iida & Tedrake.
#[derive(Parser)]
#[command(name = "hopper", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a policy of hip frequencies over a terrain.
    Simulate(simulate::Args),
    /// Optimise per-step frequency policies with the paper's Q-matrix learner: a campaign of
    /// independent learning runs in parallel.
    Optimize(optimize::Args),
    /// The one-cycle return map (Fig. 3): from apex starts (y0, ẋ0) at each ω to the next apex.
    ReturnMap(analysis::ReturnMapArgs),
    /// Fixed-frequency policies: per ω the cycles completed, distance, speed, apexes, gaits.
    Sweep(analysis::SweepArgs),
    /// Periodic apex states of the return map per ω, and their stability.
    FixedPoints(analysis::FixedPointArgs),
    /// The paper's claims measured on a robot: the scorecard of docs/fidelity.md.
    Scorecard(scorecard::Args),
    /// The paper's studies.
    #[command(subcommand)]
    Study(study::Study),
    /// Terrains to train and test on: `hopper terrain random`.
    #[command(subcommand)]
    Terrain(terrain::TerrainCmd),
    /// A shell completion script on stdout: `hopper completions bash > ~/.local/share/bash-completion/completions/hopper`.
    Completions(shell::CompletionsArgs),
    /// The man page (roff) on stdout, or in `--out`: `hopper man --out hopper.1`.
    Man(shell::ManArgs),
}

fn run(cli: Cli) -> CliResult<()> {
    match cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Optimize(a) => optimize::run(a),
        Command::ReturnMap(a) => analysis::return_map(a),
        Command::Sweep(a) => analysis::sweep(a),
        Command::FixedPoints(a) => analysis::fixed(a),
        Command::Study(s) => study::run(s),
        Command::Scorecard(a) => scorecard::run(a),
        Command::Terrain(t) => terrain::run(t),
        Command::Completions(a) => shell::completions(a, <Cli as clap::CommandFactory>::command()),
        Command::Man(a) => shell::man(a, <Cli as clap::CommandFactory>::command()),
    }
}

/// Runs the command line on `args` (the first is the program's name, as in `std::env::args_os`)
/// and returns the process exit status: 0 on success (and for `--help`, `--version`), 2 for bad
/// input, 1 for a run that could not finish, 130 after Ctrl-C. Messages go to stderr, results to
/// stdout or the `--out` files; stdout is flushed before it returns, so a host process that
/// exits without Rust's own shutdown (the Python console script) loses nothing.
///
/// Campaigns install a SIGINT handler (Ctrl-C stops the runs at their next episode and writes a
/// checkpoint); it stays installed for the life of the process.
pub fn run_from<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let code = match Cli::try_parse_from(args) {
        // clap prints help and version to stdout (exit 0) and usage errors to stderr (exit 2).
        Err(e) => {
            let _ = e.print();
            if e.use_stderr() {
                2
            } else {
                0
            }
        }
        Ok(cli) => match run(cli) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("hopper: {}", e.message);
                i32::from(e.code)
            }
        },
    };
    let _ = std::io::stdout().flush();
    code
}
