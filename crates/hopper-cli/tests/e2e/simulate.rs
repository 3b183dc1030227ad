//! `hopper simulate`.

use super::*;

#[test]
fn thirty_cycles_on_flat_ground_complete_and_the_file_is_complete() {
    let dir = tempfile::tempdir().unwrap();
    let o = hopper(dir.path(), &["simulate", "--omega", "2.7", "--cycles", "30", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc = read_json(&dir.path().join("s.json"));
    assert_eq!(doc["schema"], "hopper.sim/2");
    assert_eq!(doc["outcome"]["status"], "completed");
    assert_eq!(doc["outcome"]["cycles_completed"], 30);
    assert!(doc["outcome"]["distance"].as_f64().unwrap() > 0.5, "{}", doc["outcome"]);
    assert_eq!(doc["robot"]["name"], "calibrated", "the default robot");
    assert_eq!(doc["cycles"].as_array().unwrap().len(), 30);
    // Every trajectory array has one entry per sample at 500 Hz over 30/2.7 s.
    let n = doc["trajectory"]["t"].as_array().unwrap().len();
    assert_eq!(n, (30.0 / 2.7 * 500.0) as usize + 1);
    for key in ["x", "y", "theta1", "theta2", "foot_x", "foot_y", "mode"] {
        assert_eq!(doc["trajectory"][key].as_array().unwrap().len(), n, "{key}");
    }
    // The robot and terrain used are all there: rerunning from them gives the same bytes.
    std::fs::write(dir.path().join("r.toml"), toml_of(&doc["robot"])).unwrap();
    let o =
        hopper(dir.path(), &["simulate", "--robot", "r.toml", "--omega", "2.7", "--cycles", "30", "--out", "s2.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let again = read_json(&dir.path().join("s2.json"));
    assert_eq!(again["robot"], doc["robot"]);
    for (k, v) in doc.as_object().unwrap() {
        assert!(
            &again[k] == v,
            "{k} differs: {} vs {}",
            &again[k].to_string()[..200.min(again[k].to_string().len())],
            &v.to_string()[..200.min(v.to_string().len())]
        );
    }
    let same = std::fs::read(dir.path().join("s.json")).unwrap() == std::fs::read(dir.path().join("s2.json")).unwrap();
    assert!(same, "same document, different bytes");
}

/// The robot section of a document back as TOML.
fn toml_of(v: &serde_json::Value) -> String {
    let mut out = String::new();
    for (section, fields) in v.as_object().unwrap() {
        match fields.as_object() {
            None => out.insert_str(0, &format!("{section} = {fields}\n")),
            Some(f) => {
                out.push_str(&format!("[{section}]\n"));
                for (k, val) in f {
                    if !val.is_null() {
                        out.push_str(&format!("{k} = {val}\n"));
                    }
                }
            }
        }
    }
    out
}

#[test]
fn steps_terrain_gives_a_clear_outcome_and_csv_has_a_header() {
    let dir = tempfile::tempdir().unwrap();
    let steps = root().join("examples/terrains/steps.toml");
    let o = hopper(
        dir.path(),
        &["simulate", "--terrain", steps.to_str().unwrap(), "--omega", "2.7", "--cycles", "30", "--out", "s.csv"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = String::from_utf8_lossy(&o.stdout);
    let first = summary.split(':').next().unwrap();
    assert!(
        ["completed", "tripped", "knee_touch", "body_touch", "knee_flex_limit", "knee_ext_limit"].contains(&first),
        "{summary}"
    );
    let csv = std::fs::read_to_string(dir.path().join("s.csv")).unwrap();
    assert!(csv.starts_with("t,x,y,theta1,theta2,"));
    assert!(csv.lines().count() > 100);
}

#[test]
fn bad_input_exits_2_with_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[knee]\nflex_stop_deg = 90\n").unwrap();
    std::fs::write(
        dir.path().join("unsorted.toml"),
        "[[step]]\nx = 1.0\nheight = 0.0\n[[step]]\nx = 0.5\nheight = 0.0\n",
    )
    .unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["simulate", "--omega", "2.7", "--cycles", "3", "--robot", "missing.toml", "--out", "o.json"],
            "missing.toml",
        ),
        (
            &["simulate", "--omega", "2.7", "--cycles", "3", "--robot", "bad.toml", "--out", "o.json"],
            "knee.flex_stop_deg = 90",
        ),
        (
            &["simulate", "--omega", "2.7", "--cycles", "3", "--terrain", "unsorted.toml", "--out", "o.json"],
            "edge 2: x = 0.5",
        ),
        (&["simulate", "--omegas", "2.7,x", "--out", "o.json"], "--omegas"),
        (&["simulate", "--omega=-1", "--cycles", "3", "--out", "o.json"], "omega[1] = -1"),
        (&["simulate", "--omega", "2.7", "--cycles", "3", "--y0", "0", "--out", "o.json"], "y0 = 0"),
        (&["simulate", "--omega", "2.7", "--cycles", "3", "--out", "o.txt"], ".json or .csv"),
        (&["simulate", "--omega", "2.7", "--cycles", "3", "--out", "nodir/o.json"], "does not exist"),
        (&["simulate", "--omega", "2.7", "--out", "o.json"], "--cycles"),
        (&["simulate", "--omega", "2.7", "--cycles", "3", "--preset", "nope", "--out", "o.json"], "nope"),
        (&["simulate", "--omega", "2.7", "--cycles", "3", "--jobs", "2", "--out", "o.json"], "--mpc or --shield"),
        (&["simulate", "--mpc", "--shield", "--out", "o.json"], "--shield"),
        (&["simulate", "--omega", "2.65", "--cycles", "3", "--shield", "--out", "o.json"], "shield = 2.65 Hz"),
    ];
    for (args, needle) in cases {
        let o = hopper(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!dir.path().join("o.json").exists() && !dir.path().join("o.txt").exists());
    }
    // Nothing but the inputs is left behind (no temporary files either).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

/// `simulate --mpc`: the controller's record is in the file, its choices replay open-loop to the
/// same outcome, a model that is not the plant plans differently, and bad settings are named.
#[test]
fn the_controller_plays_records_its_work_and_plans_on_the_robot_it_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let o = hopper(dir.path(), args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let start = ["--terrain", "examples/terrains/steps.toml", "--y0", "0.04", "--xdot", "0.1"];
    let steps = root().join("examples/terrains/steps.toml");
    let steps = steps.to_str().unwrap();
    let with = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["simulate", "--cycles", "6"].iter().map(|s| s.to_string()).collect();
        v.extend(start.iter().map(|s| if *s == start[1] { steps.to_string() } else { s.to_string() }));
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let args = with(&["--mpc", "--out", "m.json"]);
    run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let doc = read_json(&dir.path().join("m.json"));
    let c = &doc["controller"];
    assert_eq!((c["decisions"].as_u64(), c["settings"]["depth"].as_u64()), (Some(6), Some(3)));
    let per: Vec<u64> =
        c["per_decision"].as_array().unwrap().iter().map(|w| w["cycles_simulated"].as_u64().unwrap()).collect();
    assert_eq!(per.iter().sum::<u64>(), c["work"]["cycles_simulated"].as_u64().unwrap());
    assert!(per.iter().all(|&n| (1..=450).contains(&n)), "{per:?}");
    // One thread or two expanding each decision: the same bytes (work counts included).
    for (jobs, out) in [("1", "m1.json"), ("2", "m2.json")] {
        run(&["simulate", "--cycles", "2", "--y0", "0.04", "--mpc", "--jobs", jobs, "--out", out]);
    }
    assert_eq!(std::fs::read(dir.path().join("m1.json")).unwrap(), std::fs::read(dir.path().join("m2.json")).unwrap());
    let o = hopper(dir.path(), &["simulate", "--mpc", "--jobs", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--jobs = 0"), "{}", stderr(&o));
    // Its frequencies, replayed open-loop, give the same run.
    let omegas: Vec<String> = doc["policy"].as_array().unwrap().iter().map(|w| w.to_string()).collect();
    let list = omegas.join(",");
    let args = with(&["--omegas", &list, "--out", "o.json"]);
    let args: Vec<String> = args.into_iter().filter(|s| s != "--cycles" && s != "6").collect();
    run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let open = read_json(&dir.path().join("o.json"));
    assert_eq!(open["outcome"], doc["outcome"]);
    // A model with a heavier body plans on itself, not on the plant.
    std::fs::write(dir.path().join("heavy.toml"), "[mass]\nmb = 0.9\n").unwrap();
    let args = with(&["--mpc", "--mpc-robot", "heavy.toml", "--out", "h.json"]);
    run(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let heavy = read_json(&dir.path().join("h.json"));
    assert_eq!(heavy["controller"]["model"]["mass"]["mb"], 0.9);
    assert_eq!(heavy["robot"], doc["robot"]);
    // Bad settings and flags are named.
    std::fs::write(dir.path().join("bad.toml"), "expand = 0\n").unwrap();
    let o = hopper(dir.path(), &["simulate", "--mpc", "bad.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("mpc.expand = 0"), "{}", stderr(&o));
    let o = hopper(dir.path(), &["simulate", "--mpc", "--omega", "2.7"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = hopper(dir.path(), &["simulate", "--cycles", "3"]);
    assert!(stderr(&o).contains("--cycles"), "{}", stderr(&o));
}
