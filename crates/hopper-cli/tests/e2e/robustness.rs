//! `hopper study robustness` at a toy size.

use crate::{fixtures, hopper, read_json, stderr};

/// Two variants: the nominal robot and friction −30 % with observation noise.
const VARIANTS: &str = "[[variant]]\nname = \"nominal\"\n\n[[variant]]\nname = \"slippery, noisy\"\n\
[variant.scale]\nground.mu_stick = 0.7\nground.mu_slide = 0.7\n\
[variant.noise]\nposition_m = 0.002\nvelocity_mps = 0.02\nangle_rad = 0.017\nrate_radps = 0.17\nseed = 1\n";

#[test]
fn the_robustness_study_is_the_same_bytes_for_any_jobs_and_tabulates_every_policy() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("v.toml"), VARIANTS).unwrap();
    std::fs::write(d.join("mpc.toml"), "depth = 1\n").unwrap();
    std::fs::write(d.join("learn.toml"), "max_steps = 3\n").unwrap();
    let o = hopper(d, &["optimize", "--config", "learn.toml", "--seeds", "1", "--episodes", "2", "--out", "c.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let args = [
        "study",
        "robustness",
        "--variants",
        "v.toml",
        "--mpc",
        "mpc.toml",
        "--policy",
        "c.json",
        "--test-seeds",
        "1000:1001",
        "--max-cycles",
        "3",
    ];
    let o1 = hopper(d, &[&args[..], &["--jobs", "1", "--out", "one.json"]].concat());
    assert!(o1.status.success(), "{}", stderr(&o1));
    let o2 = hopper(d, &[&args[..], &["--jobs", "2", "--out", "two.json"]].concat());
    assert!(o2.status.success(), "{}", stderr(&o2));
    let one = std::fs::read(d.join("one.json")).unwrap();
    assert!(one == std::fs::read(d.join("two.json")).unwrap(), "one and two threads differ");
    let doc = read_json(&d.join("one.json"));
    assert_eq!(doc["schema"], "hopper.robustness/2");
    let variants = doc["variants"].as_array().unwrap();
    assert_eq!(variants.len(), 2);
    assert_eq!(
        variants[1]["robot"]["ground"]["mu_stick"].as_f64().unwrap(),
        0.7 * variants[0]["robot"]["ground"]["mu_stick"].as_f64().unwrap()
    );
    let rows = variants[0]["rows"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["policy"].as_str().unwrap()).collect();
    assert_eq!(names[..2], ["c.json", "fixed 2.7 Hz"]);
    assert!(names[2].starts_with("model-predictive (depth 1"), "{names:?}");
    // Two terrains and the twelve starts; only the controller has a prediction error, zero on
    // the robot it plans with.
    assert_eq!(rows[0]["scores"].as_array().unwrap().len(), 14);
    assert_eq!(rows[0]["all"]["n"], 14);
    assert!(rows[0].get("prediction_error_m").is_none());
    assert_eq!(rows[2]["prediction_error_m"]["max_m"].as_f64(), Some(0.0));
    assert!(variants[1]["rows"][2]["prediction_error_m"]["median_m"].as_f64().unwrap() > 0.0);
    // Bad input: named, exit 2, no file.
    for (extra, needle) in [
        (&["--test-seeds", "9:1"][..], "--test-seeds"),
        (&["--test-seeds", "50:60"][..], "training seeds"),
        (&["--variants", "nope.toml"][..], "--variants nope.toml"),
        (&["--max-cycles", "0"][..], "--max-cycles 0"),
        // The flag's old name is still read.
        (&["--max-steps", "0"][..], "--max-cycles 0"),
    ] {
        let o = hopper(d, &[&["study", "robustness", "--no-mpc"][..], extra, &["--out", "bad.json"]].concat());
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{extra:?}: {}", stderr(&o));
        assert!(!d.join("bad.json").exists());
    }
}

/// A robustness document of the binary from before its leg cycles were named so
/// (`hopper.robustness/1`, `fixtures/README.md`) is of this command's kind: the same study
/// replaces it without `--force`, and its numbers are the old file's under the new keys.
#[test]
fn robustness_documents_of_revision_1_are_replaced_by_the_same_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for f in ["campaign-4.json", "robustness-1.json"] {
        std::fs::copy(fixtures().join(f), d.join(f)).unwrap();
    }
    let old = read_json(&d.join("robustness-1.json"));
    let args = ["study", "robustness", "--policy", "campaign-4.json", "--test-seeds", "1000:1001", "--max-cycles", "3"];
    let o = hopper(d, &[&args[..], &["--no-mpc", "--jobs", "2", "--out", "robustness-1.json"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let new = read_json(&d.join("robustness-1.json"));
    /// The old document's keys renamed as revision 2 names them, its tag and version its own.
    fn renamed(v: &serde_json::Value) -> serde_json::Value {
        match v {
            serde_json::Value::Object(m) => m
                .iter()
                .map(|(k, x)| {
                    let k = match k.as_str() {
                        "max_steps" => "max_cycles",
                        "steps" => "cycles",
                        "median_steps" => "median_cycles",
                        "mean_steps" => "mean_cycles",
                        "min_steps" => "min_cycles",
                        k => k,
                    };
                    (k.to_string(), renamed(x))
                })
                .collect(),
            serde_json::Value::Array(a) => a.iter().map(renamed).collect(),
            x => x.clone(),
        }
    }
    let mut want = renamed(&old);
    want["schema"] = "hopper.robustness/2".into();
    assert_ne!(old, want);
    assert_eq!(new, want);
}
