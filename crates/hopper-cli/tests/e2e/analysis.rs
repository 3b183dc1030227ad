//! `hopper return-map`, `sweep`, `fixed-points`, `study step-heights` and `scorecard`.

use super::*;

#[test]
fn analyses_write_their_documents() {
    let dir = tempfile::tempdir().unwrap();
    let o = hopper(
        dir.path(),
        &["return-map", "--y0", "0.03,0.05", "--xdot", "0", "--omega", "2.0:2.4:0.2", "--out", "m.json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let m = read_json(&dir.path().join("m.json"));
    assert_eq!(m["schema"], "hopper.return-map/2");
    let rows = m["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2 * 3);
    for r in rows {
        assert_eq!(r["outcome"] == "ok", r["y1"].is_number(), "{r}");
    }
    let o = hopper(dir.path(), &["sweep", "--omega", "2.1,2.7", "--cycles", "5", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = read_json(&dir.path().join("s.json"));
    assert_eq!(s["rows"].as_array().unwrap().len(), 2);
    let o = hopper(
        dir.path(),
        &["study", "step-heights", "--heights=-0.02,0.02", "--seeds", "2", "--episodes", "2", "--out", "st.json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let st = read_json(&dir.path().join("st.json"));
    assert_eq!(st["schema"], "hopper.study/4");
    let heights = st["heights"].as_array().unwrap();
    assert_eq!(heights.len(), 2);
    assert_eq!(heights[1]["terrain"]["edge"][2]["height"].as_f64().unwrap(), 0.06);
    let f = &heights[0]["final"];
    assert!(f["distance_max"].as_f64().unwrap() >= f["distance_mean"].as_f64().unwrap());
}

#[test]
fn scorecard_resamples_print_intervals_and_leave_the_document_alone() {
    let dir = tempfile::tempdir().unwrap();
    let plain = hopper(dir.path(), &["scorecard", "--random", "4", "--out", "a.json"]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    let boot = hopper(dir.path(), &["scorecard", "--random", "4", "--resamples", "40", "--out", "b.json"]);
    assert!(boot.status.success(), "{}", stderr(&boot));
    let read = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
    assert_eq!(read("a.json"), read("b.json"));
    let (plain, boot) = (String::from_utf8_lossy(&plain.stdout), String::from_utf8_lossy(&boot.stdout));
    assert!(!plain.contains("resamples"), "{plain}");
    // The claim lines are the same (the summary line after them holds the run time).
    assert_eq!(plain.lines().take(7).collect::<Vec<_>>(), boot.lines().take(7).collect::<Vec<_>>());
    let lines: Vec<&str> = boot.lines().filter(|l| l.contains("% of resamples")).collect();
    assert_eq!(lines.len(), 7, "{boot}");
    // The fixed frequencies are not resampled: claim 1's interval is a point.
    let stable = lines.iter().find(|l| l.contains("self_stable")).unwrap();
    let v = stable.split("value ").nth(1).unwrap().split(',').next().unwrap();
    assert!(stable.contains(&format!("[{v}, {v}]")), "{stable}");
}

#[test]
fn analysis_flags_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["return-map", "--y0", "0.1:0.01:0.01", "--out", "o.json"], "--y0"),
        (&["return-map", "--omega", "2,abc", "--out", "o.json"], "--omega"),
        (&["sweep", "--cycles", "0", "--out", "o.json"], "--cycles"),
        (&["sweep", "--jobs", "0", "--out", "o.json"], "--jobs"),
        (&["study", "step-heights", "--heights", "0.5", "--out", "o.json"], "height"),
        (&["scorecard", "--random", "0", "--out", "o.json"], "--random"),
        (&["scorecard", "--resamples", "2000000", "--out", "o.json"], "--resamples 2000000"),
        (&["fixed-points", "--omega=-1", "--out", "o.json"], "omega"),
    ];
    for (args, needle) in cases {
        let o = hopper(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(!dir.path().join("o.json").exists());
    }
}

/// `hopper study generalization` at a toy size: every method, and one to three episodes each.
const GEN_SMALL: [&str; 18] = [
    "study",
    "generalization",
    "--train-seeds",
    "0:1",
    "--test-seeds",
    "1000:1002",
    "--max-cycles",
    "3",
    "--runs",
    "2",
    "--episodes",
    "2",
    "--fb-episodes",
    "3",
    "--retrain-terrains",
    "2",
    "--seed",
    "4",
];

#[test]
fn the_generalization_study_is_the_same_bytes_for_any_jobs_and_bounds_the_methods() {
    let dir = tempfile::tempdir().unwrap();
    let o1 = hopper(dir.path(), &[&GEN_SMALL[..], &["--jobs", "1", "--out", "one.json"]].concat());
    assert!(o1.status.success(), "{}", stderr(&o1));
    let o2 = hopper(dir.path(), &[&GEN_SMALL[..], &["--jobs", "2", "--out", "two.json"]].concat());
    assert!(o2.status.success(), "{}", stderr(&o2));
    let one = std::fs::read(dir.path().join("one.json")).unwrap();
    assert!(one == std::fs::read(dir.path().join("two.json")).unwrap(), "one and two threads differ");
    let doc = read_json(&dir.path().join("one.json"));
    assert_eq!(doc["schema"], "hopper.generalization/5");
    let keys: Vec<&str> = doc["methods"].as_array().unwrap().iter().map(|m| m["key"].as_str().unwrap()).collect();
    assert_eq!(keys, ["fixed", "open_loop_flat", "open_loop_retrained", "feedback", "model_predictive"]);
    let m = |k: &str| doc["methods"].as_array().unwrap().iter().find(|m| m["key"] == k).unwrap().clone();
    // Training costs: 10 frequencies × 2 terrains; 2 × 2; (2 terrains + 4 courses) × 2; 2 × 3; none.
    let costs: Vec<u64> = keys.iter().map(|k| m(k)["training_episodes"].as_u64().unwrap()).collect();
    assert_eq!(costs, [20, 4, 12, 6, 0]);
    assert_eq!(m("open_loop_retrained")["test"].as_array().unwrap().len(), 2);
    assert!(m("open_loop_retrained")["starts"].is_null());
    // Asked to re-train on more terrains than the test set holds, it re-trains on every one and
    // records that many, not the number asked for.
    let mut more: Vec<&str> = GEN_SMALL.to_vec();
    let at = more.iter().position(|f| *f == "--retrain-terrains").unwrap();
    more[at + 1] = "9";
    let o = hopper(dir.path(), &[&more[..], &["--no-upper-bound", "--out", "more.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let more = read_json(&dir.path().join("more.json"));
    assert_eq!(more["protocol"]["retrain_terrains"], 3);
    let retrained = more["methods"].as_array().unwrap().iter().find(|m| m["key"] == "open_loop_retrained").unwrap();
    assert_eq!(retrained["test"].as_array().unwrap().len(), 3);
    assert_eq!(m("feedback")["starts"].as_array().unwrap().len(), 12);
    // The controller survives all 3 cycles everywhere; every other method is a share of it, on
    // the terrains, from the starts and on the Fig. 7 course of 3, 5, 7 and 9 cm.
    for s in m("model_predictive")["test"].as_array().unwrap() {
        assert_eq!(s["cycles"], 3);
    }
    let share = &m("fixed")["share_of_controller"];
    let pooled = m("fixed")["bins"].as_array().unwrap().iter().find(|b| b["cm"] == "0–3").unwrap().clone();
    let pooled_share = share["bins"].as_array().unwrap().iter().find(|b| b["cm"] == "0–3").unwrap();
    assert_eq!(pooled_share["cycles"].as_f64().unwrap(), pooled["mean_cycles"].as_f64().unwrap() / 3.0);
    let mean = |row: &serde_json::Value, what: &str| {
        let v = row[what].as_array().unwrap();
        v.iter().map(|s| s["distance"].as_f64().unwrap()).sum::<f64>() / v.len() as f64
    };
    let starts = share["starts"]["distance"].as_f64().unwrap();
    assert!((starts - mean(&m("fixed"), "starts") / mean(&m("model_predictive"), "starts")).abs() < 1e-12);
    let heights: Vec<f64> =
        m("fixed")["course"].as_array().unwrap().iter().map(|c| c["height_m"].as_f64().unwrap()).collect();
    assert_eq!(heights, [0.03, 0.05, 0.07, 0.09]);
    let course = share["course"]["distance"].as_f64().unwrap();
    assert!((course - mean(&m("fixed"), "course") / mean(&m("model_predictive"), "course")).abs() < 1e-12);
    assert_eq!(m("open_loop_retrained")["course"].as_array().unwrap().len(), 4);
    // The floor replays as `hopper simulate` on the same generated terrain.
    let fixed_hz = m("fixed")["name"].as_str().unwrap().split(' ').nth(1).unwrap().to_string();
    let o = hopper(
        dir.path(),
        &["terrain", "random", "--seed", "1001", "--kind", "mixed", "--max-height", "0.02", "--out", "t.toml"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let o = hopper(
        dir.path(),
        &["simulate", "--omega", &fixed_hz, "--cycles", "3", "--terrain", "t.toml", "--out", "s.json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = read_json(&dir.path().join("s.json"));
    assert_eq!(m("fixed")["test"][1]["distance"], s["outcome"]["distance"]);
}

/// A `--policy` row is the file played as `hopper simulate --policy` plays it: a feedback
/// campaign written by `hopper optimize`, on a test terrain and from a perturbed start.
#[test]
fn a_policy_file_row_is_the_file_replayed() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("learn.toml"), "max_steps = 3\n").unwrap();
    let o = hopper(
        dir.path(),
        &[
            "optimize",
            "--policy",
            "feedback",
            "--config",
            "learn.toml",
            "--runs",
            "2",
            "--episodes",
            "3",
            "--out",
            "campaign.json",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let study = [&GEN_SMALL[..], &["--no-upper-bound", "--policy", "campaign.json", "--linear", "mine=campaign.json"]];
    let o = hopper(dir.path(), &[&study.concat()[..], &["--out", "g.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let doc = read_json(&dir.path().join("g.json"));
    let rows: Vec<&serde_json::Value> = doc["methods"].as_array().unwrap().iter().collect();
    let names: Vec<&str> = rows.iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(&names[names.len() - 2..], ["campaign", "mine"]);
    let (row, named) = (rows[rows.len() - 2], rows[rows.len() - 1]);
    assert_eq!(row["test"], named["test"]);
    assert_eq!(row["training_episodes"], 6);
    let o = hopper(
        dir.path(),
        &["terrain", "random", "--seed", "1002", "--kind", "mixed", "--max-height", "0.03", "--out", "t.toml"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for (flags, score) in
        [(&["--terrain", "t.toml"][..], &row["test"][2]), (&["--y0", "0.05", "--xdot", "0.2"][..], &row["starts"][11])]
    {
        let o =
            hopper(dir.path(), &[&["simulate", "--policy", "campaign.json"][..], flags, &["--out", "s.json"]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let s = read_json(&dir.path().join("s.json"));
        assert_eq!(score["distance"], s["outcome"]["distance"], "{flags:?}");
        assert_eq!(score["cycles"], s["outcome"]["cycles_completed"], "{flags:?}");
    }
    // --reuse of a study without the files copies its learnt rows and plays only the files'
    // (2 rows × (3 terrains + 12 starts + 4 course heights)): the same bytes as computing all.
    let o = hopper(dir.path(), &[&GEN_SMALL[..], &["--no-mpc", "--out", "base.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = hopper(dir.path(), &[&study.concat()[..], &["--reuse", "base.json", "--out", "r.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("evaluation 38 episodes"), "{:?}", o.stdout);
    let bytes = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
    assert!(bytes("r.json") == bytes("g.json"), "a reused study differs from the computed one");
    // An edited document, or one of another protocol, is refused, naming the field.
    let mut edited = read_json(&dir.path().join("base.json"));
    edited["methods"][1]["test"][0]["distance"] = serde_json::json!(12.5);
    std::fs::write(dir.path().join("edited.json"), serde_json::to_string(&edited).unwrap()).unwrap();
    let mut longer = GEN_SMALL.to_vec();
    let at = longer.iter().position(|f| *f == "--max-cycles").unwrap();
    longer[at + 1] = "4";
    for (flags, needle) in [
        ([&GEN_SMALL[..], &["--reuse", "edited.json"]].concat(), "--reuse edited.json: digest = "),
        (
            [&longer[..], &["--reuse", "base.json"]].concat(),
            "--reuse protocol.max_cycles = 3 there, 4 here: the reused document is of another study",
        ),
    ] {
        let o = hopper(dir.path(), &[&flags[..], &["--out", "x.json"]].concat());
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{:?} lacks {needle:?}", stderr(&o));
    }
    // A name taken by another row is refused.
    let o = hopper(dir.path(), &[&GEN_TINY[..], &["--policy", "feedback=campaign.json", "--out", "h.json"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("policy feedback = \"feedback\": the row's name is taken"), "{}", stderr(&o));
}

/// A small study (every flag here is refused before any work); the flags under test add the rest.
/// It gives the cycles by `--max-steps`, the old name of `--max-cycles`, still read.
const GEN_TINY: [&str; 11] = [
    "study",
    "generalization",
    "--max-steps",
    "2",
    "--runs",
    "1",
    "--episodes",
    "1",
    "--retrain-terrains",
    "1",
    "--no-upper-bound",
];

#[test]
fn bad_generalization_flags_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "[[bins]]\nquantity = \"xdoot\"\nedges = [0.1]\n").unwrap();
    std::fs::write(dir.path().join("lin.json"), "{\"schema\": \"hopper.linear/1\"}").unwrap();
    for (flags, needle) in [
        (&["--test-seeds", "90:105"][..], "--test-seeds 90:105: must not overlap the training seeds 0:99"),
        (&["--train-seeds", "9:3"][..], "--train-seeds 9:3"),
        (&["--test-seeds", "x:3"][..], "--test-seeds \"x:3\": \"x\" is not a seed"),
        (&["--fb-episodes", "0"][..], "--fb-episodes 0"),
        (&["--max-height", "0.5"][..], "--max-height 0.5"),
        (&["--config", "bad.toml"][..], "bins[0].quantity = \"xdoot\""),
        (&["--linear", "lin.json"][..], "policy lin: "),
        (&["--jobs", "100000"][..], "--jobs"),
    ] {
        let o = hopper(dir.path(), &[&GEN_TINY[..], flags, &["--out", "g.json"]].concat());
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{flags:?}: {:?} lacks {needle:?}", stderr(&o));
        assert!(!dir.path().join("g.json").exists());
    }
}

/// The return-map and fixed-point files of the binary from before the tags took the hyphen
/// (`fixtures/README.md`) are the same documents under the old tag: the new binary writes the
/// same bytes with the new tag, and replaces the old file without `--force` (its own kind).
#[test]
fn return_map_and_fixed_point_files_of_the_older_tags_are_their_kind() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = fixtures();
    let runs: [(&[&str], &str, &str, &str); 2] = [
        (
            &["return-map", "--y0", "0.03,0.05", "--xdot", "0,0.2", "--omega", "2.5,2.7"],
            "return-map.json",
            "hopper.return_map/1",
            "hopper.return-map/2",
        ),
        (
            &["fixed-points", "--omega", "2.5,2.7", "--y0", "0.03", "--xdot", "0"],
            "fixed-points.json",
            "hopper.fixed_points/1",
            "hopper.fixed-points/2",
        ),
    ];
    for (args, name, old, new) in runs {
        let before = std::fs::read_to_string(fixtures.join(name)).unwrap();
        assert_eq!(read_json(&fixtures.join(name))["schema"], old);
        std::fs::write(dir.path().join(name), &before).unwrap();
        let o = hopper(dir.path(), &[args, &["--jobs", "2", "--out", name]].concat());
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let ours = std::fs::read_to_string(dir.path().join(name)).unwrap();
        assert_eq!(ours, before.replace(&format!("\"{old}\""), &format!("\"{new}\"")), "{name}");
    }
}

/// The study and scorecard files, now typed documents in the core, are the bytes the CLI wrote
/// when it assembled them itself (`fixtures/README.md` says how those were made).
#[test]
fn study_and_scorecard_files_keep_their_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = fixtures();
    let runs: [(&[&str], &str); 2] = [
        (
            &["study", "step-heights", "--heights=-0.02,0.02", "--seeds", "2", "--episodes", "3", "--jobs", "2"],
            "study.json",
        ),
        (&["scorecard", "--random", "2", "--jobs", "2"], "scorecard.json"),
    ];
    for (args, name) in runs {
        let o = hopper(dir.path(), &[args, &["--out", name]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let ours = std::fs::read(dir.path().join(name)).unwrap();
        assert!(ours == std::fs::read(fixtures.join(name)).unwrap(), "{name} differs from the fixture");
    }
}

/// A generalisation document of the binary from before its leg cycles were named so
/// (`hopper.generalization/4`: `max_steps`, `steps`, `median_steps`, `mean_steps`;
/// `fixtures/README.md`) is reused as written, checked by its digest over its own bytes: the
/// study reusing it is the same bytes as the study computed afresh, and an edited copy is
/// refused naming the digest. The committed benchmark documents, kept in that revision, are
/// reused too.
#[test]
fn generalization_documents_of_revision_4_are_reused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(fixtures().join("generalization-4.json"), d.join("old.json")).unwrap();
    let old = std::fs::read_to_string(d.join("old.json")).unwrap();
    assert!(old.contains("\"schema\":\"hopper.generalization/4\"") && old.contains("\"mean_steps\":"));
    let o = hopper(d, &[&GEN_SMALL[..], &["--no-mpc", "--out", "fresh.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = hopper(d, &[&GEN_SMALL[..], &["--no-mpc", "--reuse", "old.json", "--out", "reused.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = |f: &str| std::fs::read(d.join(f)).unwrap();
    assert!(bytes("reused.json") == bytes("fresh.json"), "the study reusing the /4 file differs");
    assert_eq!(read_json(&d.join("fresh.json"))["schema"], "hopper.generalization/5");
    let edited = old.replacen("\"steps\":3", "\"steps\":2", 1);
    assert_ne!(edited, old);
    std::fs::write(d.join("edited.json"), edited).unwrap();
    let o = hopper(d, &[&GEN_SMALL[..], &["--no-mpc", "--reuse", "edited.json", "--out", "x.json"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--reuse edited.json: digest = "), "{}", stderr(&o));
    // The committed documents: of another protocol than this toy study, so refused for it, but
    // past their digest check.
    for f in ["examples/benchmark/generalization.json", "examples/benchmark/sb3/generalization-students.json"] {
        let o = hopper(
            d,
            &[&GEN_SMALL[..], &["--no-mpc", "--reuse", root().join(f).to_str().unwrap(), "--out", "x.json"]].concat(),
        );
        assert_eq!(o.status.code(), Some(2), "{f}: {}", stderr(&o));
        assert!(stderr(&o).contains("the reused document is of another study"), "{f}: {}", stderr(&o));
    }
}

/// A `--shielded` row is the file played as `hopper simulate --policy FILE --shield` plays it,
/// under the study's controller, and is not taken for the file played alone.
#[test]
fn a_shielded_row_is_the_file_replayed_under_the_shield() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("learn.toml"), "max_steps = 3\n").unwrap();
    let optimize = ["optimize", "--policy", "feedback", "--config", "learn.toml", "--runs", "1", "--episodes", "3"];
    let o = hopper(dir.path(), &[&optimize[..], &["--out", "campaign.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let study = [&GEN_SMALL[..], &["--policy", "alone=campaign.json", "--shielded", "sh=campaign.json"]].concat();
    let o = hopper(dir.path(), &[&study[..], &["--out", "g.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let doc = read_json(&dir.path().join("g.json"));
    let m = |k: &str| doc["methods"].as_array().unwrap().iter().find(|m| m["key"] == k).unwrap().clone();
    let (alone, sh, mpc) = (m("alone"), m("sh"), m("model_predictive"));
    assert_eq!(sh["shield"], doc["controller"]);
    assert!(alone.get("shield").is_none() && alone.get("decision_work").is_none());
    // Judging the file's actions costs fewer lookahead cycles a decision than deciding.
    let per = |r: &serde_json::Value| r["decision_work"]["cycles_per_decision"].as_f64().unwrap();
    assert!(per(&sh) > 0.0 && per(&sh) < per(&mpc), "{} against {}", per(&sh), per(&mpc));
    let o = hopper(
        dir.path(),
        &["terrain", "random", "--seed", "1002", "--kind", "mixed", "--max-height", "0.03", "--out", "t.toml"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for (flags, score) in
        [(&["--terrain", "t.toml"][..], &sh["test"][2]), (&["--y0", "0.05", "--xdot", "0.2"][..], &sh["starts"][11])]
    {
        let replay = [&["simulate", "--policy", "campaign.json", "--shield"][..], flags, &["--out", "s.json"]].concat();
        let o = hopper(dir.path(), &replay);
        assert!(o.status.success(), "{}", stderr(&o));
        let s = read_json(&dir.path().join("s.json"));
        assert_eq!(score["distance"], s["outcome"]["distance"], "{flags:?}");
        assert_eq!(score["cycles"], s["outcome"]["cycles_completed"], "{flags:?}");
        assert_eq!(s["shield"]["controller"]["settings"], doc["controller"], "{flags:?}");
    }
    // Reused, the shielded row is copied only for a shielded file: the same bytes again.
    let o = hopper(dir.path(), &[&study[..], &["--reuse", "g.json", "--out", "r.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("evaluation 0 episodes"), "{:?}", o.stdout);
    let bytes = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
    assert!(bytes("r.json") == bytes("g.json"), "a reused study differs from the computed one");
    let swapped = [&GEN_SMALL[..], &["--policy", "sh=campaign.json", "--reuse", "g.json", "--out", "w.json"]].concat();
    let o = hopper(dir.path(), &swapped);
    assert!(o.status.success(), "{}", stderr(&o));
    let w = read_json(&dir.path().join("w.json"));
    let row = w["methods"].as_array().unwrap().iter().find(|m| m["key"] == "sh").unwrap().clone();
    assert!(row.get("shield").is_none());
    assert_eq!(row["test"], alone["test"]);
    // Without the controller there is no shield.
    let o =
        hopper(dir.path(), &[&GEN_SMALL[..], &["--no-mpc", "--shielded", "campaign.json", "--out", "x.json"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shielded campaign.json: needs the controller"), "{}", stderr(&o));
    assert!(!dir.path().join("x.json").exists());
}
