//! `hopper optimize`: determinism across thread counts, interrupt and resume, replay, errors.

use std::io::BufRead;
use std::process::Stdio;
use std::time::Instant;

use super::*;

const LEARN: &str = "max_steps = 12\nalpha = 0.3\n";

fn setup() -> tempfile::TempDir {
    dir_with_learn_config(LEARN)
}

#[test]
fn results_are_byte_identical_whatever_the_thread_count() {
    let dir = setup();
    let common = ["optimize", "--config", "learn.toml", "--seeds", "3", "--episodes", "4", "--seed", "7"];
    let o1 = hopper(dir.path(), &[&common[..], &["--jobs", "1", "--out", "one.json"]].concat());
    assert!(o1.status.success(), "{}", stderr(&o1));
    // `--runs` and its old name `--seeds` are one flag.
    let renamed: Vec<&str> = common.iter().map(|&f| if f == "--seeds" { "--runs" } else { f }).collect();
    let o2 = hopper(dir.path(), &[&renamed[..], &["--jobs", "2", "--out", "two.json"]].concat());
    assert!(o2.status.success(), "{}", stderr(&o2));
    let (a, b) =
        (std::fs::read(dir.path().join("one.json")).unwrap(), std::fs::read(dir.path().join("two.json")).unwrap());
    assert!(a == b, "one and two threads (and --seeds, --runs) gave different files");
    let doc = read_json(&dir.path().join("one.json"));
    assert_eq!(doc["schema"], "hopper.campaign/5");
    assert_eq!(doc["partial"], false);
    assert_eq!(doc["config"]["learner"]["max_cycles"], 12);
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    assert_eq!(runs[0]["distance"].as_array().unwrap().len(), 4);
    assert_eq!(doc["summary"]["distance_mean"].as_array().unwrap().len(), 4);
    // A different campaign seed gives different runs.
    let o3 = hopper(
        dir.path(),
        &[
            "optimize",
            "--config",
            "learn.toml",
            "--seeds",
            "3",
            "--episodes",
            "4",
            "--seed",
            "8",
            "--out",
            "three.json",
        ],
    );
    assert!(o3.status.success());
    assert!(std::fs::read(dir.path().join("three.json")).unwrap() != a);
    // The best policy replays to its recorded distance.
    let best = &doc["summary"]["best"];
    let o = hopper(dir.path(), &["simulate", "--policy", "one.json", "--out", "replay.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let replay = read_json(&dir.path().join("replay.json"));
    assert_eq!(replay["outcome"]["distance"], best["distance"]);
    let run1 = &runs[1]["best"];
    let o = hopper(dir.path(), &["simulate", "--policy", "one.json#1", "--out", "replay1.json"]);
    assert!(o.status.success());
    assert_eq!(read_json(&dir.path().join("replay1.json"))["outcome"]["distance"], run1["distance"]);
    let o = hopper(dir.path(), &["simulate", "--policy", "one.json#9"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("9"));
}

#[test]
fn a_replay_runs_on_the_campaigns_terrain_robot_and_start() {
    let dir = setup();
    let steps = root().join("examples/terrains/steps.toml");
    let o = hopper(
        dir.path(),
        &["optimize", "--config", "learn.toml", "--seeds", "2", "--episodes", "3", "--preset", "paper", "--y0", "0.04"]
            .iter()
            .copied()
            .chain(["--terrain", steps.to_str().unwrap(), "--out", "c.json"])
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let best = read_json(&dir.path().join("c.json"))["summary"]["best"].clone();
    let o = hopper(dir.path(), &["simulate", "--policy", "c.json", "--out", "r.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&dir.path().join("r.json"));
    assert_eq!(r["outcome"]["distance"], best["distance"]);
    assert_eq!(r["robot"]["name"], "paper");
    assert_eq!(r["start"]["y0"], 0.04);
    assert_eq!(r["terrain"]["edge"].as_array().unwrap().len(), 3);
    // A flag overrides the campaign's choice.
    let o = hopper(dir.path(), &["simulate", "--policy", "c.json", "--y0", "0.03", "--out", "r2.json"]);
    assert!(o.status.success());
    assert_eq!(read_json(&dir.path().join("r2.json"))["start"]["y0"], 0.03);
}

#[test]
fn an_interrupted_campaign_resumes_to_the_uninterrupted_result() {
    let dir = setup();
    let args = ["optimize", "--config", "learn.toml", "--seeds", "6", "--episodes", "8"];
    let full = hopper(dir.path(), &[&args[..], &["--jobs", "2", "--out", "full.json"]].concat());
    assert!(full.status.success(), "{}", stderr(&full));

    let mut child = std::process::Command::new(hopper_bin())
        .args([&args[..], &["--jobs", "1", "--out", "part.json"]].concat())
        .current_dir(dir.path())
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // Press Ctrl-C as soon as the first run has finished: five are still to do.
    let t0 = Instant::now();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = String::new();
    for line in lines.by_ref() {
        let line = line.unwrap();
        seen.push_str(&line);
        seen.push('\n');
        if line.contains("run") && line.contains("done") {
            break;
        }
    }
    let status = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    seen.push_str(&rest.join("\n"));
    let out = child.wait_with_output().unwrap();
    let err = seen;
    if out.status.success() {
        panic!("the campaign finished in {:?} before it could be interrupted\n{err}", t0.elapsed());
    }
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted") && err.contains("--resume"), "{err}");
    let part = read_json(&dir.path().join("part.json"));
    assert_eq!(part["partial"], true);
    assert!(part["runs"].as_array().unwrap().len() < 6);

    // As the README shows it: the file holds the whole configuration.
    let resumed = hopper(dir.path(), &["optimize", "--resume", "part.json"]);
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let same =
        std::fs::read(dir.path().join("part.json")).unwrap() == std::fs::read(dir.path().join("full.json")).unwrap();
    assert!(same, "the resumed campaign differs from the uninterrupted one");

    // Resuming with different settings is refused, naming what differs.
    let o = hopper(
        dir.path(),
        &[
            "optimize",
            "--config",
            "learn.toml",
            "--seeds",
            "6",
            "--episodes",
            "9",
            "--resume",
            "full.json",
            "--out",
            "x.json",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("episodes"), "{}", stderr(&o));
}

#[test]
fn bad_campaign_input_is_named() {
    let dir = setup();
    std::fs::write(dir.path().join("bad.toml"), "alpha = 2.0\n").unwrap();
    std::fs::write(dir.path().join("typo.toml"), "alpah = 0.2\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["optimize", "--config", "bad.toml", "--out", "o.json"], "alpha = 2"),
        (&["optimize", "--config", "typo.toml", "--out", "o.json"], "alpah"),
        (&["optimize", "--runs", "0", "--out", "o.json"], "--runs = 0"),
        (&["optimize", "--seeds", "0", "--out", "o.json"], "--runs = 0"),
        (&["optimize", "--jobs", "0", "--out", "o.json"], "--jobs"),
        (&["optimize", "--resume", "missing.json", "--out", "o.json"], "missing.json"),
        (&["optimize", "--y0=-1", "--out", "o.json"], "y0"),
    ];
    for (args, needle) in cases {
        let o = hopper(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!dir.path().join("o.json").exists());
    }
}
