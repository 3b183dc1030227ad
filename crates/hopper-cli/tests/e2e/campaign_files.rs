//! Campaign files kept safe: a resumed file is checked in full, an output is checked writable
//! before the work, a finished result is not replaced by accident, two writers of one file are
//! refused, and a resume takes its configuration from the file.

use std::io::BufRead;
use std::process::{Child, Stdio};

use super::*;

const LEARN: &str = "max_steps = 12\nalpha = 0.3\n";

/// A folder with `learn.toml` and a complete campaign `c.json` of 4 runs × 3 episodes, made by
/// `hopper optimize`.
fn campaign() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("learn.toml"), LEARN).unwrap();
    let o = hopper(
        dir.path(),
        &["optimize", "--config", "learn.toml", "--seeds", "4", "--episodes", "3", "--out", "c.json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    dir
}

/// A long campaign in `dir` writing `out`, started once its first progress line is out.
fn long_campaign(dir: &Path, out: &str) -> (Child, std::io::Lines<std::io::BufReader<std::process::ChildStderr>>) {
    let mut child = std::process::Command::new(hopper_bin())
        .args([
            "optimize",
            "--config",
            "learn.toml",
            "--seeds",
            "200",
            "--episodes",
            "100",
            "--jobs",
            "1",
            "--out",
            out,
        ])
        .current_dir(dir)
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let first = lines.next().expect("a progress line").unwrap();
    assert!(first.contains("optimize"), "{first}");
    (child, lines)
}

#[test]
fn a_resumed_file_is_checked_in_full_and_edits_are_found() {
    let dir = campaign();
    let d = dir.path();
    edited(d, "short.json", |doc| {
        doc["runs"][1]["distance"].as_array_mut().unwrap().truncate(1);
        doc["runs"][1]["cycles"].as_array_mut().unwrap().truncate(1);
    });
    edited(d, "dup.json", |doc| {
        let r = doc["runs"][0].clone();
        doc["runs"].as_array_mut().unwrap().insert(1, r);
    });
    edited(d, "beyond.json", |doc| doc["runs"][3]["seed"] = 7.into());
    edited(d, "distance.json", |doc| doc["runs"][2]["distance"][0] = 999.0.into());
    edited(d, "best.json", |doc| doc["summary"]["best"]["distance"] = 999.0.into());
    edited(d, "partial.json", |doc| doc["partial"] = true.into());
    edited(d, "nodigest.json", |doc| {
        doc["runs"][0].as_object_mut().unwrap().remove("digest");
    });
    let cases = [
        ("short.json", "entries"),
        ("dup.json", "twice"),
        ("beyond.json", "seeds = 4"),
        ("distance.json", "digest"),
        ("best.json", "summary"),
        ("partial.json", "partial"),
        ("nodigest.json", "digest"),
    ];
    for (file, needle) in cases {
        let o = hopper(d, &["optimize", "--resume", file, "--out", "o.json"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains(file) && err.contains(needle), "{file}: {err}");
        assert!(!d.join("o.json").exists(), "{file}");
    }
    // The real file resumes (nothing to do) to the same bytes.
    let o = hopper(d, &["optimize", "--resume", "c.json", "--out", "again.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(d.join("again.json")).unwrap() == std::fs::read(d.join("c.json")).unwrap());
}

#[test]
fn an_unwritable_out_is_found_before_the_work() {
    let dir = campaign();
    let d = dir.path();
    std::fs::create_dir(d.join("folder")).unwrap();
    let cases: &[&[&str]] = &[
        &["optimize", "--config", "learn.toml", "--seeds", "2", "--episodes", "2", "--out", "folder"],
        &["optimize", "--config", "learn.toml", "--seeds", "2", "--episodes", "2", "--out", "nowhere/c.json"],
        &["simulate", "--omega", "2.7", "--cycles", "2", "--out", "folder"],
        &["sweep", "--omega", "2.5", "--cycles", "2", "--out", "folder"],
        &["return-map", "--omega", "2.5", "--y0", "0.03", "--xdot", "0", "--out", "folder"],
    ];
    for args in cases {
        let o = hopper(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("--out"), "{args:?}: {err}");
        assert!(!err.contains("run 0 done"), "{args:?}: found only after the work: {err}");
    }
}

#[test]
fn a_checkpoint_that_cannot_be_written_stops_the_campaign() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("learn.toml"), LEARN).unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    let (mut child, lines) = long_campaign(dir.path(), "sub/c.json");
    // The folder goes away under the running campaign: its first checkpoint (after 10 s) fails.
    std::fs::remove_dir_all(dir.path().join("sub")).unwrap();
    let err: Vec<String> = lines.map_while(Result::ok).collect();
    let status = child.wait().unwrap();
    let err = err.join("\n");
    assert_eq!(status.code(), Some(1), "{err}");
    assert!(err.contains("checkpoint") && err.contains("sub/c.json"), "{err}");
    assert!(!err.contains("run 199 done"), "it ran to the end: {err}");
}

#[test]
fn a_complete_result_is_not_replaced_without_force() {
    let dir = campaign();
    let d = dir.path();
    let before = std::fs::read(d.join("c.json")).unwrap();
    let args = ["optimize", "--config", "learn.toml", "--seeds", "2", "--episodes", "2", "--out", "c.json"];
    let o = hopper(d, &args);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force") && stderr(&o).contains("complete"), "{}", stderr(&o));
    assert!(std::fs::read(d.join("c.json")).unwrap() == before, "the finished result was touched");
    let o = hopper(d, &[&args[..], &["--force"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&d.join("c.json"))["config"]["seeds"], 2);
}

#[test]
fn a_second_writer_of_one_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("learn.toml"), LEARN).unwrap();
    let (mut child, _lines) = long_campaign(d, "c.json");
    let o = hopper(d, &["optimize", "--config", "learn.toml", "--seeds", "2", "--episodes", "2", "--out", "c.json"]);
    let err = stderr(&o);
    let status = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let first = child.wait().unwrap();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another hopper") && err.contains("c.json"), "{err}");
    assert_eq!(first.code(), Some(130), "the first writer was interrupted, not disturbed");
    assert_eq!(read_json(&d.join("c.json"))["config"]["seeds"], 200, "the first writer's file");
}

#[test]
fn a_resume_takes_its_configuration_from_the_file() {
    let dir = campaign();
    let d = dir.path();
    // No flag at all: the file's configuration, and the same bytes.
    let o = hopper(d, &["optimize", "--resume", "c.json", "--out", "r.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(d.join("r.json")).unwrap() == std::fs::read(d.join("c.json")).unwrap());
    // Flags that agree with the file are accepted; one that differs is named with both values.
    let o =
        hopper(d, &["optimize", "--resume", "c.json", "--config", "learn.toml", "--seeds", "4", "--out", "r2.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cases: &[(&[&str], &str)] = &[
        (&["--seeds", "5"], "seeds = 4"),
        (&["--preset", "paper"], "robot."),
        (&["--y0", "0.05"], "start.y0"),
        (&["--seed", "3"], "seed = 0"),
    ];
    for (flags, needle) in cases {
        let o = hopper(d, &[&["optimize", "--resume", "c.json", "--out", "x.json"], *flags].concat());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(flags[0]) && err.contains(needle), "{flags:?}: {err}");
        assert!(!d.join("x.json").exists());
    }
}

/// Campaign files of the binary from before the run count and run index were named `runs` and
/// `run` in the code (`fixtures/README.md`) keep their keys, so they still replay; they
/// are `hopper.campaign/1` files, whose config carries no digest, so they are not resumed.
#[test]
fn files_of_the_previous_binary_replay_and_are_not_resumed() {
    let dir = dir_with_learn_config("max_steps = 6\n");
    let d = dir.path();
    let fixtures = fixtures();
    for name in ["campaign.json", "partial.json"] {
        std::fs::copy(fixtures.join(name), d.join(name)).unwrap();
    }
    let o = hopper(d, &["simulate", "--policy", "campaign.json#1", "--out", "replay.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run1 = &read_json(&d.join("campaign.json"))["runs"][1]["best"];
    assert_eq!(read_json(&d.join("replay.json"))["outcome"]["distance"], run1["distance"]);
    let o = hopper(d, &["simulate", "--policy", "partial.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["campaign.json", "partial.json"] {
        let before = std::fs::read(d.join(name)).unwrap();
        let o = hopper(d, &["optimize", "--resume", name, "--jobs", "2"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains("hopper.campaign/1") && err.contains("not resumed"), "{err}");
        assert!(std::fs::read(d.join(name)).unwrap() == before, "{name} was touched");
    }
}

/// Campaign files of the binary from before the terrain's edges and the leg steps' cycles were
/// named so (`hopper.campaign/2`, `fixtures/README.md`) are read with their keys and digests as
/// written: a run replays, and a partial one resumes into the same `hopper.campaign/5` bytes as
/// the whole campaign run afresh.
#[test]
fn files_of_the_previous_revision_replay_and_resume_into_the_current_one() {
    let dir = dir_with_learn_config("max_steps = 6\n");
    let d = dir.path();
    std::fs::copy(root().join("examples/terrains/steps.toml"), d.join("steps.toml")).unwrap();
    for name in ["campaign-2.json", "partial-2.json"] {
        std::fs::copy(fixtures().join(name), d.join(name)).unwrap();
        assert_eq!(read_json(&d.join(name))["schema"], "hopper.campaign/2");
    }
    let o = hopper(d, &["simulate", "--policy", "campaign-2.json#1", "--out", "replay.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run1 = &read_json(&d.join("campaign-2.json"))["runs"][1]["best"];
    assert_eq!(read_json(&d.join("replay.json"))["outcome"]["distance"], run1["distance"]);
    let o = hopper(d, &["optimize", "--resume", "partial-2.json", "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fresh = [
        "optimize",
        "--config",
        "learn.toml",
        "--terrain",
        "steps.toml",
        "--runs",
        "5",
        "--episodes",
        "400",
        "--seed",
        "4",
        "--jobs",
        "2",
        "--out",
        "fresh.json",
    ];
    let o = hopper(d, &fresh);
    assert!(o.status.success(), "{}", stderr(&o));
    let resumed = std::fs::read_to_string(d.join("partial-2.json")).unwrap();
    assert_eq!(read_json(&d.join("fresh.json"))["schema"], "hopper.campaign/5");
    assert!(resumed == std::fs::read_to_string(d.join("fresh.json")).unwrap(), "the resumed file differs");
    // An edited older file is refused as a current one is.
    let text = std::fs::read_to_string(d.join("campaign-2.json")).unwrap();
    std::fs::write(d.join("edited.json"), text.replacen("\"height\":0.02", "\"height\":0.03", 1)).unwrap();
    let o = hopper(d, &["simulate", "--policy", "edited.json"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("config_digest"), "{}", stderr(&o));
}

/// Feedback campaign files of the binary from before the learner's `max_steps` and the greedy
/// play's `steps` were named `max_cycles` and `cycles` (`hopper.campaign/4`,
/// `fixtures/README.md`) are read with their keys and digests as written: a run replays its
/// greedy distance, a partial one resumes into the same `hopper.campaign/5` bytes as the
/// campaign run afresh, and an edited greedy play is refused naming the run's digest.
#[test]
fn feedback_files_of_revision_4_replay_and_resume_into_the_current_one() {
    let dir = dir_with_learn_config("max_cycles = 6\n");
    let d = dir.path();
    for name in ["campaign-4.json", "partial-4.json"] {
        std::fs::copy(fixtures().join(name), d.join(name)).unwrap();
        let doc = read_json(&d.join(name));
        assert_eq!((&doc["schema"], &doc["config"]["learner"]["max_steps"]), (&"hopper.campaign/4".into(), &6.into()));
    }
    let run1 = read_json(&d.join("campaign-4.json"))["runs"][1]["greedy"].clone();
    assert!(run1["steps"].as_u64().is_some(), "{run1}");
    let o = hopper(d, &["simulate", "--policy", "campaign-4.json#1", "--out", "replay.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let replay = read_json(&d.join("replay.json"));
    assert_eq!(
        (&replay["outcome"]["distance"], &replay["outcome"]["cycles_completed"]),
        (&run1["distance"], &run1["steps"])
    );
    let o = hopper(d, &["optimize", "--resume", "partial-4.json", "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fresh = [
        "optimize",
        "--policy",
        "feedback",
        "--config",
        "learn.toml",
        "--terrain-random",
        "mixed",
        "--terrain-seeds",
        "0:2",
        "--runs",
        "3",
        "--episodes",
        "120",
        "--seed",
        "4",
        "--jobs",
        "2",
        "--out",
        "fresh.json",
    ];
    let o = hopper(d, &fresh);
    assert!(o.status.success(), "{}", stderr(&o));
    let resumed = std::fs::read_to_string(d.join("partial-4.json")).unwrap();
    let doc = read_json(&d.join("fresh.json"));
    assert_eq!((&doc["schema"], &doc["config"]["learner"]["max_cycles"]), (&"hopper.campaign/5".into(), &6.into()));
    assert!(doc["runs"][0]["greedy"]["cycles"].as_u64().is_some() && doc["runs"][0]["greedy"].get("steps").is_none());
    assert!(resumed == std::fs::read_to_string(d.join("fresh.json")).unwrap(), "the resumed file differs");
    // An edited greedy play of the older file is refused, naming the run.
    let text = std::fs::read_to_string(d.join("campaign-4.json")).unwrap();
    let greedy = format!("\"greedy\":{{\"distance\":{},\"steps\":{}", run1["distance"], run1["steps"]);
    assert!(text.contains(&greedy), "{greedy}");
    let more = run1["steps"].as_u64().unwrap() + 1;
    let edited = text.replacen(&greedy, &format!("\"greedy\":{{\"distance\":{},\"steps\":{more}", run1["distance"]), 1);
    std::fs::write(d.join("edited.json"), edited).unwrap();
    let o = hopper(d, &["simulate", "--policy", "edited.json#1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("runs[1]") && stderr(&o).contains("digest"), "{}", stderr(&o));
}
