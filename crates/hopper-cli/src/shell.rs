//! `hopper completions SHELL` and `hopper man`: what a shell and `man` need, generated from the
//! same clap definition as the flags themselves (`clap_complete`, `clap_mangen`).

use std::io::Write;
use std::path::PathBuf;

use crate::error::{CliError, CliResult};
use crate::io;

/// Flags of `hopper completions`.
#[derive(clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

/// Flags of `hopper man`.
#[derive(clap::Args)]
pub struct ManArgs {
    /// Write the page to this file (atomically) instead of stdout: `hopper.1`.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Replace `--out` even when it already holds a file.
    #[arg(long)]
    force: bool,
}

/// Prints the completion script of `cmd` for the shell asked for.
pub fn completions(a: CompletionsArgs, mut cmd: clap::Command) -> CliResult<()> {
    let mut out = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, "hopper", &mut out);
    print_bytes(&out)
}

/// The man page of `cmd` (roff), on stdout or in `--out`.
pub fn man(a: ManArgs, cmd: clap::Command) -> CliResult<()> {
    let mut page = Vec::new();
    clap_mangen::Man::new(cmd).render(&mut page).map_err(|e| CliError::runtime(format!("man page: {e}")))?;
    match a.out {
        Some(path) => {
            // A page is no kind of file hopper knows, so any file already there needs --force.
            let _lock = io::prepare_out(&path, &[], a.force)?;
            io::write_atomic(&path, &page)
        }
        None => print_bytes(&page),
    }
}

fn print_bytes(bytes: &[u8]) -> CliResult<()> {
    let mut stdout = std::io::stdout().lock();
    stdout.write_all(bytes).and_then(|()| stdout.flush()).map_err(|e| CliError::runtime(format!("stdout: {e}")))
}
