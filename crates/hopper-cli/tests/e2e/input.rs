//! Bad and hostile input across commands: robot files over presets, negative values, ranges that
//! cannot be counted, requests too large for memory or threads, one-line TOML errors.

use super::*;

/// The `outcome` of `hopper simulate ARGS --out s.json` run in `dir`, and its `robot`.
fn simulated(dir: &Path, args: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let o = hopper(dir, &[&["simulate", "--omega", "2.7", "--cycles", "27", "--out", "s.json"], args].concat());
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    let doc = read_json(&dir.join("s.json"));
    (doc["outcome"].clone(), doc["robot"].clone())
}

#[test]
fn a_robot_file_overrides_the_preset_in_use() {
    let dir = tempfile::tempdir().unwrap();
    // The value both presets already have: the file changes nothing.
    std::fs::write(dir.path().join("f.toml"), "[mass]\nmb = 0.58\n").unwrap();
    let (default, robot) = simulated(dir.path(), &[]);
    assert_eq!(robot["preset"], "calibrated");
    let (with_file, robot_file) = simulated(dir.path(), &["--robot", "f.toml"]);
    assert_eq!(with_file, default, "--robot f.toml must start from the default preset");
    assert_eq!(robot_file, robot);
    let (paper, paper_robot) = simulated(dir.path(), &["--preset", "paper"]);
    assert_ne!(paper["distance"], default["distance"], "the presets differ on this policy");
    let (paper_file, robot) = simulated(dir.path(), &["--preset", "paper", "--robot", "f.toml"]);
    assert_eq!(paper_file, paper);
    assert_eq!(robot, paper_robot);
    assert_eq!(robot["preset"], "paper");
    // A file may name its own base, and must then agree with --preset.
    std::fs::write(dir.path().join("p.toml"), "preset = \"paper\"\n[mass]\nmb = 0.58\n").unwrap();
    assert_eq!(simulated(dir.path(), &["--robot", "p.toml"]).0, paper);
    let o = hopper(
        dir.path(),
        &["simulate", "--omega", "2.7", "--cycles", "2", "--robot", "p.toml", "--preset", "calibrated"],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("preset"), "{}", stderr(&o));
}

#[test]
fn negative_values_after_a_space_are_read_then_checked_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let o = hopper(dir.path(), &["simulate", "--omega", "2.7", "--cycles", "3", "--xdot", "-0.2", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&dir.path().join("s.json"))["start"]["xdot0"], -0.2);
    let cases: &[&[&str]] = &[
        &["simulate", "--omega", "-1", "--cycles", "3"],
        &["simulate", "--omegas", "-1,2", "--out", "x.json"],
        &["simulate", "--omega", "2.7", "--cycles", "3", "--y0", "-0.01"],
        &["simulate", "--omega", "2.7", "--cycles", "3", "--xdot", "-20"],
        &["simulate", "--omega", "2.7", "--cycles", "3", "--sample-rate", "-5"],
        &["return-map", "--omega", "-1:2:0.5", "--out", "x.json"],
        &["return-map", "--xdot", "-20,0", "--out", "x.json"],
        &["sweep", "--omega", "2.5", "--xdot", "-30", "--out", "x.json"],
        &["fixed-points", "--y0", "-0.02", "--out", "x.json"],
        &["optimize", "--y0", "-0.01", "--out", "x.json"],
    ];
    for args in cases {
        let o = hopper(dir.path(), args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
        let flag = args.iter().rev().find(|a| a.starts_with("--") && **a != "--out" && **a != "--cycles").unwrap();
        assert!(err.contains(flag), "{args:?} must name {flag}: {err}");
        assert!(!dir.path().join("x.json").exists());
    }
    let o = hopper(dir.path(), &["sweep", "--omega", "2.5", "--cycles", "2", "--xdot", "-0.2", "--out", "sw.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_range_that_cannot_be_counted_is_refused_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[&[&str]] = &[
        &["return-map", "--omega", "1.5:3.5:1e-300", "--out", "x.json"],
        &["sweep", "--omega", "1.5:3.5:1e-300", "--out", "x.json"],
        &["fixed-points", "--omega", "1.5:3.5:1e-300", "--out", "x.json"],
        &["study", "step-heights", "--heights", "0:0.01:1e-300", "--out", "x.json"],
        &["return-map", "--omega", "2:2.00000001:1e-13", "--out", "x.json"],
    ];
    for args in cases {
        let o = hopper(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("--omega") || stderr(&o).contains("--heights"), "{args:?}: {}", stderr(&o));
        assert!(!dir.path().join("x.json").exists());
    }
}

#[test]
fn requests_too_large_are_refused_naming_size_and_limit() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["simulate", "--omega", "2.7", "--cycles", "100000", "--sample-rate", "100000"], "samples"),
        (
            &[
                "return-map",
                "--y0",
                "0.01:0.1:0.0001",
                "--xdot",
                "0:1:0.001",
                "--omega",
                "1.5:3.5:0.01",
                "--out",
                "x.json",
            ],
            "points",
        ),
        (&["sweep", "--omega", "1:3:0.00002", "--cycles", "100000", "--out", "x.json"], "motor cycles"),
        (&["optimize", "--seeds", "1000000", "--episodes", "1000000", "--out", "x.json"], "episodes"),
    ];
    for (args, unit) in cases {
        let o = hopper(dir.path(), args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(unit) && err.contains("limit"), "{args:?}: {err}");
        assert!(!dir.path().join("x.json").exists());
    }
    for cmd in [&["optimize"][..], &["sweep"], &["return-map"], &["fixed-points"], &["scorecard"]] {
        let o = hopper(dir.path(), &[cmd, &["--jobs", "10000", "--out", "x.json"][..]].concat());
        assert_eq!(o.status.code(), Some(2), "{cmd:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("--jobs") && stderr(&o).contains("256"), "{cmd:?}: {}", stderr(&o));
    }
}

#[test]
fn toml_faults_take_one_line_and_large_values_print_short() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("syntax.toml"), "[mass]\nmb = \n").unwrap();
    std::fs::write(dir.path().join("huge.toml"), "[mass]\nmb = 1e300\n").unwrap();
    std::fs::write(dir.path().join("learn.toml"), "alpha = 0.2\nalpah = 1\n").unwrap();
    std::fs::write(dir.path().join("t.toml"), "[[step]]\nx = 1e300\nheight = 0.01\nwidth = 3\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["simulate", "--omega", "2.7", "--cycles", "2", "--robot", "syntax.toml"], "line 2"),
        (&["simulate", "--omega", "2.7", "--cycles", "2", "--robot", "huge.toml"], "1e300"),
        (&["optimize", "--config", "learn.toml", "--out", "x.json"], "alpah"),
        (&["simulate", "--omega", "2.7", "--cycles", "2", "--terrain", "t.toml"], "width"),
        (&["simulate", "--omega", "1e300", "--cycles", "2"], "1e300"),
    ];
    for (args, needle) in cases {
        let o = hopper(dir.path(), args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: one line, got {err}");
        assert!(err.contains(needle) && err.len() < 300, "{args:?}: {err}");
    }
}
