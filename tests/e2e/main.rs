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
use std::sync::OnceLock;

/// The `hopper` binary, built once for this test run in the same profile as the tests.
pub fn hopper_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let mut cmd = Command::new(env!("CARGO"));
        cmd.args(["build", "--quiet", "-p", "hopper-cli", "--bin", "hopper"]);
        if !cfg!(debug_assertions) {
            cmd.arg("--release");
        }
        let status = cmd.current_dir(root()).status().expect("cargo runs");
        assert!(status.success(), "building hopper failed");
        // This test executable lives in target/<profile>/deps/.
        let exe = std::env::current_exe().unwrap();
        let bin = exe.parent().unwrap().parent().unwrap().join(format!("hopper{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.exists(), "no binary at {}", bin.display());
        bin
    })
}

/// The workspace root.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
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
