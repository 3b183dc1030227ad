//! Files the user may have edited are checked before they are trusted, finished results of
//! another kind are not replaced, and inputs are read within a bound (issue 27).

use super::*;

/// A folder with `learn.toml` and a campaign `c.json` of 3 runs × 3 episodes by `hopper optimize`.
fn campaign() -> tempfile::TempDir {
    let dir = dir_with_learn_config("max_steps = 6\n");
    let args =
        ["optimize", "--config", "learn.toml", "--runs", "3", "--episodes", "3", "--jobs", "1", "--out", "c.json"];
    let o = hopper(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    dir
}

#[test]
fn an_edited_config_is_neither_resumed_nor_replayed() {
    let dir = campaign();
    let d = dir.path();
    // A partial file (3 of 4 runs), its runs and summary untouched, whose config claims
    // settings its runs never used: a resume would make run 3 with them.
    let partial = |doc: &mut serde_json::Value| {
        doc["config"]["seeds"] = 4.into();
        doc["partial"] = true.into();
    };
    edited(d, "mass.json", |doc| {
        partial(doc);
        doc["config"]["robot"]["mass"]["mb"] = 5.0.into();
    });
    edited(d, "seed.json", |doc| {
        partial(doc);
        doc["config"]["seed"] = 9.into();
    });
    edited(d, "alpha.json", |doc| {
        partial(doc);
        doc["config"]["learner"]["alpha"] = 0.9.into();
    });
    edited(d, "start.json", |doc| {
        partial(doc);
        doc["config"]["start"]["y0"] = 0.05.into();
    });
    edited(d, "nodigest.json", |doc| {
        doc.as_object_mut().unwrap().remove("config_digest");
    });
    for file in ["mass.json", "seed.json", "alpha.json", "start.json", "nodigest.json"] {
        let o = hopper(d, &["optimize", "--resume", file, "--jobs", "1"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains(file) && err.contains("config_digest"), "{file}: {err}");
        let o = hopper(d, &["simulate", "--policy", file]);
        assert_eq!(o.status.code(), Some(2), "{file}: {}", stderr(&o));
        assert!(stderr(&o).contains("config_digest"), "{file}: {}", stderr(&o));
    }
    // The file as written resumes (nothing to do) to its own bytes, and replays.
    let o = hopper(d, &["optimize", "--resume", "c.json", "--out", "again.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(d.join("again.json")).unwrap() == std::fs::read(d.join("c.json")).unwrap());
    assert!(hopper(d, &["simulate", "--policy", "c.json"]).status.success());
}

#[test]
fn a_file_of_another_kind_is_not_replaced_without_force() {
    let dir = campaign();
    let d = dir.path();
    std::fs::write(d.join("notes.txt"), "my notes\n").unwrap();
    let before = |name: &str| std::fs::read(d.join(name)).unwrap();
    let (campaign, learn, notes) = (before("c.json"), before("learn.toml"), before("notes.txt"));
    let o = hopper(d, &["simulate", "--omega", "2.7", "--cycles", "3", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let sim = before("s.json");
    let cases: &[(&[&str], &str, &str)] = &[
        (&["simulate", "--policy", "c.json", "--out", "c.json"], "c.json", "hopper.campaign/5"),
        (&["terrain", "random", "--out", "learn.toml"], "learn.toml", "hopper did not write"),
        (&["simulate", "--omega", "2.7", "--cycles", "3", "--out", "notes.json"], "notes.json", ""),
        (
            &["optimize", "--config", "learn.toml", "--runs", "1", "--episodes", "1", "--out", "s.json"],
            "s.json",
            "hopper.sim/2",
        ),
        (&["sweep", "--omega", "2.5", "--cycles", "2", "--out", "c.json"], "c.json", "hopper.campaign/5"),
    ];
    std::fs::copy(d.join("notes.txt"), d.join("notes.json")).unwrap();
    for (args, file, holds) in cases {
        let o = hopper(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(file) && err.contains(holds) && err.contains("--force"), "{args:?}: {err}");
    }
    assert!(before("c.json") == campaign && before("learn.toml") == learn && before("s.json") == sim);
    assert!(before("notes.json") == notes);
    // An output of the command's own kind is rewritten; --force replaces another kind.
    let o = hopper(d, &["simulate", "--omega", "2.5", "--cycles", "3", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(before("s.json") != sim);
    let o = hopper(d, &["terrain", "random", "--out", "learn.toml", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(before("learn.toml") != learn);
}

#[test]
fn no_lock_file_outlives_its_writer() {
    let dir = campaign();
    let o = hopper(dir.path(), &["simulate", "--omega", "2.7", "--cycles", "2", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    assert_eq!(names, ["c.json", "learn.toml", "s.json"]);
}

#[test]
fn file_flags_are_read_within_a_bound() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A sparse file above the limit: refused by its size, before it is read.
    let big = std::fs::File::create(d.join("big.toml")).unwrap();
    big.set_len(300 << 20).unwrap();
    let o = hopper(d, &["simulate", "--robot", "big.toml", "--omega", "2.7", "--cycles", "2"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--robot big.toml") && err.contains("314572800 bytes") && err.contains("256 MiB"), "{err}");
    // An endless stream is refused, not read into memory.
    let cases: &[&[&str]] = &[
        &["simulate", "--terrain", "/dev/zero", "--omega", "2.7", "--cycles", "2"],
        &["simulate", "--policy", "/dev/zero"],
        &["optimize", "--resume", "/dev/zero", "--out", "o.json"],
        &["optimize", "--config", "/dev/zero", "--runs", "1", "--out", "o.json"],
    ];
    for args in cases {
        let o = hopper(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(args[1]) && err.contains("/dev/zero") && err.contains("not a text file"),
            "{args:?}: {err}"
        );
    }
}

/// `hopper ARGS` in `dir`, its stderr piped, signalled with `signal` once a stderr line
/// containing `wait_for` is out; returns its exit code and its stderr.
fn signalled(dir: &Path, args: &[&str], wait_for: &str, signal: &str) -> (Option<i32>, String) {
    use std::io::BufRead;
    let mut child = std::process::Command::new(hopper_bin())
        .args(args)
        .current_dir(dir)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stderr.take().unwrap()).lines();
    let mut seen = vec![];
    for line in lines.by_ref() {
        let line = line.unwrap();
        let found = line.contains(wait_for);
        seen.push(line);
        if found {
            break;
        }
    }
    let status = std::process::Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    seen.extend(lines.map_while(Result::ok));
    (child.wait().unwrap().code(), seen.join("\n"))
}

#[test]
fn sigterm_writes_the_final_checkpoint_as_sigint_does() {
    let dir = dir_with_learn_config("max_steps = 12\n");
    let d = dir.path();
    let args =
        ["optimize", "--config", "learn.toml", "--runs", "200", "--episodes", "20", "--jobs", "1", "--out", "c.json"];
    let (code, err) = signalled(d, &args, "run 0 done", "-TERM");
    assert_eq!(code, Some(130), "{err}");
    assert!(err.contains("interrupted") && err.contains("--resume c.json"), "{err}");
    let doc = read_json(&d.join("c.json"));
    assert_eq!(doc["partial"], true);
    assert!(!doc["runs"].as_array().unwrap().is_empty(), "run 0 was done before the signal");
    assert!(!d.join(".c.json.lock").exists(), "the lock file outlived the writer");
}

#[test]
fn the_scorecard_bootstrap_shows_progress_and_answers_ctrl_c() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["scorecard", "--random", "2", "--resamples", "1000000", "--jobs", "1", "--out", "card.json"];
    let (code, err) = signalled(dir.path(), &args, "bootstrap:", "-INT");
    assert_eq!(code, Some(130), "{err}");
    assert!(err.contains("resamples") && err.contains("interrupted during the bootstrap"), "{err}");
    assert!(!dir.path().join("card.json").exists());
}

#[test]
fn an_episode_s_simulated_time_and_q_tables_are_bounded_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("slow.toml"), "actions_hz = [1e-300]\n").unwrap();
    let edges: Vec<String> = (0..99_999).map(|i| format!("{}", i as f64 * 1e-5)).collect();
    let bins = format!("[[bins]]\nquantity = \"xdot\"\nedges = [{}]\n", edges.join(", "));
    std::fs::write(d.join("big.toml"), bins).unwrap();
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["optimize", "--config", "slow.toml", "--runs", "1", "--episodes", "1", "--out", "o.json"],
            "simulated time",
            "100000 s per episode",
        ),
        (
            &["optimize", "--policy", "feedback", "--config", "slow.toml", "--runs", "1", "--out", "o.json"],
            "simulated time",
            "100000 s per episode",
        ),
        (&["simulate", "--omega", "0.001", "--cycles", "200"], "simulated time", "100000 s per episode"),
        (
            &["optimize", "--policy", "feedback", "--config", "big.toml", "--runs", "1000", "--out", "o.json"],
            "feedback Q tables",
            "4 GiB",
        ),
    ];
    for (args, what, limit) in cases {
        let o = hopper(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(what) && err.contains(limit), "{args:?}: {err}");
        assert!(!d.join("o.json").exists(), "{args:?}");
    }
    // A linear file whose band reaches down to 1 µHz, and one over an unsorted terrain.
    let lin = |center: f64, half: f64, steps: serde_json::Value| {
        serde_json::json!({
            "schema": "hopper.linear/1", "version": "test", "robot": {}, "terrain": {"name": "t", "step": steps},
            "start": {"y0": 0.03, "xdot0": 0.0}, "max_cycles": 13,
            "policy": {"ahead_m": [], "scale": vec![0.5; 7], "weights": vec![0.0; 7], "bias": 0.0,
                       "center_hz": center, "half_range_hz": half},
            "training": {"optimiser": "none", "episodes": 0, "settings": {}},
            "replay": {"distance": 0.0, "cycles": 0, "outcome": "completed"},
        })
        .to_string()
    };
    std::fs::write(d.join("slow.json"), lin(2.0, 2.0 - 1e-6, serde_json::json!([]))).unwrap();
    let unsorted = serde_json::json!([{"x": 0.8, "height": 0.01}, {"x": 0.4, "height": 0.0}]);
    std::fs::write(d.join("unsorted.json"), lin(2.7, 0.8, unsorted)).unwrap();
    for (file, needle) in [("slow.json", "simulated time"), ("unsorted.json", "edge 2")] {
        let o = hopper(d, &["simulate", "--policy", file]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains(file) && err.contains(needle), "{file}: {err}");
    }
}

#[test]
fn flags_a_command_would_ignore_are_refused_and_replays_say_their_limit() {
    let dir = campaign();
    let d = dir.path();
    std::fs::write(d.join("nobins.toml"), "max_steps = 6\nbins = []\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["simulate", "--policy", "c.json", "--cycles", "5"], "--cycles"),
        (&["terrain", "random", "--kind", "mixed", "--height", "5", "--out", "t.toml"], "--height = 5"),
        (
            &["optimize", "--policy", "feedback", "--config", "nobins.toml", "--runs", "1", "--out", "o.json"],
            "bins = []",
        ),
        (
            &[
                "optimize",
                "--terrain-random",
                "paper-steps",
                "--terrain-seeds",
                "0:3",
                "--runs",
                "1",
                "--out",
                "o.json",
            ],
            "paper-steps",
        ),
    ];
    for (args, needle) in cases {
        let o = hopper(d, args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!d.join("o.json").exists() && !d.join("t.toml").exists(), "{args:?}");
    }
    // A linear policy allowed 30 cycles says so, however many it completed.
    let lin = serde_json::json!({
        "schema": "hopper.linear/1", "version": "test", "robot": {}, "terrain": {"name": "flat", "step": []},
        "start": {"y0": 0.03, "xdot0": 0.0}, "max_steps": 30,
        "policy": {"ahead_m": [], "scale": vec![0.5; 7], "weights": vec![0.0; 7], "bias": 0.0,
                   "center_hz": 2.7, "half_range_hz": 0.8},
        "training": {"optimiser": "none", "episodes": 0, "settings": {}},
        "replay": {"distance": 0.0, "cycles": 0, "outcome": "completed"},
    });
    std::fs::write(d.join("lin.json"), lin.to_string()).unwrap();
    let o = hopper(d, &["simulate", "--policy", "lin.json"]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains(" of 30 cycles"), "{out}");
}

#[cfg(target_os = "linux")]
/// Whether process `pid` has a handler of its own for SIGINT (Linux: the `SigCgt` mask of
/// `/proc/PID/status`).
fn catches_sigint(pid: u32) -> bool {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let mask = status.lines().find_map(|l| l.strip_prefix("SigCgt:")).map(str::trim).unwrap_or("0");
    u64::from_str_radix(mask, 16).unwrap() & (1 << (2 - 1)) != 0
}

#[cfg(target_os = "linux")]
#[test]
fn ctrl_c_is_answered_within_one_long_motor_cycle() {
    // One episode of one cycle at 1e-5 Hz: the whole 1e5 s budget, millions of integrator steps
    // (a check between cycles only would let it run until the step limit fails it, exit 1).
    let dir = dir_with_learn_config("actions_hz = [1e-5]\nmax_steps = 1\n");
    let d = dir.path();
    let args =
        ["optimize", "--config", "learn.toml", "--runs", "1", "--episodes", "1", "--jobs", "1", "--out", "c.json"];
    let mut child = std::process::Command::new(hopper_bin())
        .args(args)
        .current_dir(d)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    while !catches_sigint(child.id()) {
        assert!(child.try_wait().unwrap().is_none(), "hopper ended before it caught SIGINT");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // Into the cycle (its integration takes tens of seconds).
    std::thread::sleep(std::time::Duration::from_millis(500));
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted: wrote 0 of 1 runs"), "{err}");
    assert_eq!(read_json(&d.join("c.json"))["partial"], true);
}
