//! `hopper optimize --policy feedback`: determinism, replay anywhere, terrain sets, bad bins.

use super::*;

const LEARN: &str = "max_steps = 12\n";

fn setup() -> tempfile::TempDir {
    dir_with_learn_config(LEARN)
}

#[test]
fn feedback_campaigns_are_byte_identical_and_replay_their_greedy_distance() {
    let dir = setup();
    let common = [
        "optimize",
        "--policy",
        "feedback",
        "--config",
        "learn.toml",
        "--seeds",
        "3",
        "--episodes",
        "4",
        "--terrain-random",
        "mixed",
        "--terrain-seeds",
        "5:7",
    ];
    let o1 = hopper(dir.path(), &[&common[..], &["--jobs", "1", "--out", "one.json"]].concat());
    assert!(o1.status.success(), "{}", stderr(&o1));
    let o2 = hopper(dir.path(), &[&common[..], &["--jobs", "2", "--out", "two.json"]].concat());
    assert!(o2.status.success(), "{}", stderr(&o2));
    let one = std::fs::read(dir.path().join("one.json")).unwrap();
    assert!(one == std::fs::read(dir.path().join("two.json")).unwrap(), "one and two threads differ");
    let doc = read_json(&dir.path().join("one.json"));
    let config = &doc["config"];
    assert_eq!(config["policy"], "feedback");
    // The file holds the policy in full: the default bins were written out, and the terrains.
    assert_eq!(config["learner"]["bins"].as_array().unwrap().len(), 3);
    assert_eq!(config["extra_terrains"].as_array().unwrap().len(), 2);
    let runs = doc["runs"].as_array().unwrap();
    assert_eq!(runs[0]["q"].as_array().unwrap().len(), 80);
    // Replay: the run whose greedy play went farthest, on the first training terrain.
    let best = runs.iter().map(|r| r["greedy"]["distance"].as_f64().unwrap()).fold(f64::MIN, f64::max);
    let o = hopper(dir.path(), &["simulate", "--policy", "one.json", "--out", "r.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&dir.path().join("r.json"))["outcome"]["distance"].as_f64().unwrap(), best);
    let o = hopper(dir.path(), &["simulate", "--policy", "one.json#2", "--out", "r2.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&dir.path().join("r2.json"))["outcome"]["distance"], runs[2]["greedy"]["distance"]);
    // Anywhere else: another terrain and start.
    let steps = root().join("examples/terrains/steps.toml");
    let o = hopper(
        dir.path(),
        &["simulate", "--policy", "one.json", "--terrain", steps.to_str().unwrap(), "--y0", "0.025", "--xdot", "0.1"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // The same campaign over the same terrains written as files, given as a folder and as a
    // glob, is the same campaign.
    std::fs::create_dir(dir.path().join("train")).unwrap();
    for seed in 5..=7 {
        let out = format!("train/t{seed}.toml");
        let o = hopper(dir.path(), &["terrain", "random", "--seed", &seed.to_string(), "--out", &out]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let files = &common[..common.len() - 4];
    for (set, out) in [("train", "dir.json"), ("train/*.toml", "glob.json")] {
        let o = hopper(dir.path(), &[files, &["--terrain", set, "--out", out]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let d = read_json(&dir.path().join(out));
        assert_eq!(d["runs"], doc["runs"], "--terrain {set}");
    }
}

#[test]
fn bad_feedback_configs_exit_2_naming_the_field() {
    let dir = setup();
    let cases = [
        ("[[bins]]\nquantity = \"xdoot\"\nedges = [0.1]\n", "feedback", "bins[0].quantity = \"xdoot\""),
        (
            "[[bins]]\nquantity = \"xdot\"\nedges = [0.1]\n[[bins]]\nquantity = \"ydot\"\nedges = [0.2, 0.1]\n",
            "feedback",
            "bins[1].edges[1] = 0.1",
        ),
        ("[[bins]]\nquantity = \"xdot\"\nedges = [0.1]\n", "open-loop", "bins = 1 bins"),
    ];
    for (toml, policy, needle) in cases {
        std::fs::write(dir.path().join("bad.toml"), toml).unwrap();
        let o = hopper(
            dir.path(),
            &["optimize", "--policy", policy, "--config", "bad.toml", "--seeds", "1", "--episodes", "1"],
        );
        assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle) && stderr(&o).contains("bad.toml"), "{needle}: {}", stderr(&o));
    }
    for (args, needle) in [
        (&["--policy", "fedback"][..], "policy = \"fedback\""),
        (&["--terrain", "nowhere/*.toml"][..], "no terrain files"),
        (&["--terrain-random", "mixed", "--terrain-seeds", "9:3"][..], "B is below A"),
        (&["--terrain-random", "hills", "--terrain-seeds", "0:3"][..], "\"hills\""),
    ] {
        let o = hopper(dir.path(), &[&["optimize", "--seeds", "1", "--episodes", "1"][..], args].concat());
        assert_eq!(o.status.code(), Some(2), "{needle}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{needle}: {}", stderr(&o));
    }
    assert!(!dir.path().join("results.json").exists());
}

#[test]
fn an_interrupted_feedback_campaign_resumes_to_the_uninterrupted_result() {
    use std::io::BufRead;
    let dir = setup();
    let args = ["optimize", "--policy", "feedback", "--config", "learn.toml", "--seeds", "6", "--episodes", "8"];
    let full = hopper(dir.path(), &[&args[..], &["--jobs", "2", "--out", "full.json"]].concat());
    assert!(full.status.success(), "{}", stderr(&full));
    let mut child = std::process::Command::new(hopper_bin())
        .args([&args[..], &["--jobs", "1", "--out", "part.json"]].concat())
        .current_dir(dir.path())
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Ctrl-C once the first run is done: five are still to do.
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    for line in lines.by_ref() {
        let line = line.unwrap();
        if line.contains("run") && line.contains("done") {
            break;
        }
    }
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", rest.join("\n"));
    let part = read_json(&dir.path().join("part.json"));
    assert_eq!(part["partial"], true);
    assert_eq!(part["config"]["policy"], "feedback");
    let resumed = hopper(dir.path(), &[&args[..], &["--resume", "part.json"]].concat());
    assert!(resumed.status.success(), "{}", stderr(&resumed));
    let same =
        std::fs::read(dir.path().join("part.json")).unwrap() == std::fs::read(dir.path().join("full.json")).unwrap();
    assert!(same, "the resumed feedback campaign differs from the uninterrupted one");
}

#[test]
fn a_linear_policy_file_replays_anywhere_and_bad_ones_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let steps = root().join("examples/terrains/steps.toml");
    let steps = steps.to_str().unwrap();
    // The recorded replay: 2.7 Hz for 30 cycles over the example steps, from y0 = 0.035 m.
    let o = hopper(
        dir.path(),
        &["simulate", "--omega", "2.7", "--cycles", "30", "--terrain", steps, "--y0", "0.035", "--out", "s.json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let sim = read_json(&dir.path().join("s.json"));
    // A linear policy whose weights are all 0 plays its band's centre, 2.7 Hz, every cycle.
    let n = 7 + 2;
    let mut lin = serde_json::json!({
        "schema": "hopper.linear/1", "version": "test", "robot": sim["robot"], "terrain": sim["terrain"],
        "start": sim["start"], "max_cycles": 30,
        "policy": {"ahead_m": [0.2, 0.4], "scale": vec![0.5; n], "weights": vec![0.0; n], "bias": 0.0,
                   "center_hz": 2.7, "half_range_hz": 0.8},
        "training": {"optimiser": "none", "episodes": 0, "settings": {}},
        "replay": {"distance": sim["outcome"]["distance"], "cycles": sim["outcome"]["cycles_completed"],
                   "outcome": sim["outcome"]["status"]},
    });
    std::fs::write(dir.path().join("lin.json"), lin.to_string()).unwrap();
    let o = hopper(dir.path(), &["simulate", "--policy", "lin.json", "--out", "r.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&dir.path().join("r.json"));
    assert_eq!(r["outcome"], sim["outcome"]);
    assert_eq!(r["outcome"]["distance"], lin["replay"]["distance"]);
    assert_eq!(r["terrain"], sim["terrain"]);
    // Anywhere else: flags choose the terrain and start.
    let o =
        hopper(dir.path(), &["simulate", "--policy", "lin.json", "--y0", "0.02", "--xdot", "0.1", "--out", "f.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&dir.path().join("f.json"))["start"], serde_json::json!({"y0": 0.02, "xdot0": 0.1}));
    // One policy per file; bad entries are named.
    let o = hopper(dir.path(), &["simulate", "--policy", "lin.json#1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("drop '#1'"), "{}", stderr(&o));
    lin["policy"]["weights"] = serde_json::json!(vec![0.0; n - 1]);
    std::fs::write(dir.path().join("bad.json"), lin.to_string()).unwrap();
    let o = hopper(dir.path(), &["simulate", "--policy", "bad.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("policy.weights = 8 entries"), "{}", stderr(&o));
}
