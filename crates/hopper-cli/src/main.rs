//! `hopper`: simulate, analyse and optimise Iida & Tedrake's compliant one-legged hopper.
//!
//! A thin shell: it parses flags and files, calls `hopper-core`, and writes JSON.

mod analysis;
mod error;
mod generalization;
mod io;
mod optimize;
mod ranges;
mod runner;
mod scorecard;
mod simulate;
mod study;
mod terrain;
mod terrains;

use std::process::ExitCode;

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
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // clap prints help and version to stdout (exit 0) and usage errors to stderr (exit 2).
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hopper: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
