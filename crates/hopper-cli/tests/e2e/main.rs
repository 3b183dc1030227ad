//! End-to-end tests: the real `hopper` binary on real files, one harness with a module per
//! command.

mod analysis;
mod campaign_files;
mod feedback;
mod input;
mod optimize;
mod robustness;
mod simulate;
mod terrain;
mod trust;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `hopper` binary Cargo built for these tests.
pub fn hopper_bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_hopper"))
}

/// The workspace root (this crate is `crates/hopper-cli`).
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .expect("crates/hopper-cli is two levels below the root")
}

/// This harness's folder of files written by an earlier hopper (`fixtures/README.md`).
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/e2e/fixtures")
}

/// Runs `hopper ARGS` in `dir`.
pub fn hopper(dir: &Path, args: &[&str]) -> Output {
    Command::new(hopper_bin()).args(args).current_dir(dir).output().expect("hopper runs")
}

/// stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `c.json` in `dir` with `edit` applied, written to `name` (a campaign file tampered with).
pub fn edited(dir: &Path, name: &str, edit: impl FnOnce(&mut serde_json::Value)) {
    let mut doc = read_json(&dir.join("c.json"));
    edit(&mut doc);
    std::fs::write(dir.join(name), serde_json::to_string(&doc).unwrap()).unwrap();
}

/// Reads a JSON file.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A temporary folder holding `learn.toml` with the learner settings `learn`.
pub fn dir_with_learn_config(learn: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("learn.toml"), learn).unwrap();
    dir
}
