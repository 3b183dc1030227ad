//! The campaign's tests: they run small campaigns and read their documents back.

use super::*;
use crate::learn::feedback::default_bins;
use crate::learn::LearnerConfig;
use crate::params::RobotParams;
use crate::sim::{simulate, Robot, SimOptions};
use crate::terrain::Terrain;

fn small() -> CampaignConfig {
    let learner = LearnerConfig { max_cycles: 8, ..Default::default() };
    CampaignConfig::new(RobotParams::default().resolved().unwrap(), Terrain::flat(), learner, 3, 4)
}

#[test]
fn a_run_is_selected_by_its_index_not_its_position() {
    assert_eq!(select_run(&[0, 4], None, Some(4)).unwrap(), 1);
    assert_eq!(select_run(&[0, 4], Some(4), None).unwrap(), 1);
    let e = select_run(&[0, 4], None, Some(1)).unwrap_err().to_string();
    assert!(e.contains("run = 1") && e.contains("0, 4"), "{e}");
    assert!(select_run(&[], None, None).is_err());
    assert_eq!(PolicySpec::parse("a/c.json#12").unwrap(), PolicySpec { file: "a/c.json".into(), run: Some(12) });
    assert_eq!(PolicySpec::parse("c.json").unwrap(), PolicySpec { file: "c.json".into(), run: None });
    for bad in ["c.json#", "c.json#x", "c.json#+1", "c.json#-1"] {
        assert!(PolicySpec::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn runs_depend_only_on_their_index() {
    let c = small();
    let none = || false;
    let a = run_one(&c, 2, &|| {}, &none).unwrap().unwrap();
    let b = run_one(&c, 2, &|| {}, &none).unwrap().unwrap();
    assert_eq!(a, b);
    let other = run_one(&c, 1, &|| {}, &none).unwrap().unwrap();
    assert_ne!(a.actions, other.actions);
    assert_eq!(a.distance.len(), 4);
    assert!(a.best.distance >= a.distance.iter().cloned().fold(f64::MIN, f64::max));
    assert_eq!(a.q.len(), 8);
}

#[test]
fn the_best_policy_replays_to_the_best_distance() {
    let c = small();
    let r = run_one(&c, 0, &|| {}, &|| false).unwrap().unwrap();
    let robot = Robot::new(c.robot.clone()).unwrap();
    let res = simulate(&robot, &c.terrain, &c.start, &r.best.policy, &SimOptions::default()).unwrap();
    assert_eq!(res.outcome.distance, r.best.distance);
    assert_eq!(res.outcome.cycles_completed, r.best.cycles);
}

#[test]
fn cancelling_drops_the_run_and_summaries_cover_all_runs() {
    let c = small();
    assert_eq!(run_one(&c, 0, &|| {}, &|| true).unwrap(), None);
    let runs: Vec<_> = (0..3).rev().map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
    let doc = CampaignDoc::new(c.clone(), runs.clone());
    assert!(!doc.partial);
    assert_eq!(doc.runs.iter().map(|r| r.run).collect::<Vec<_>>(), vec![0, 1, 2]);
    let s = doc.summary.as_ref().unwrap();
    let mean0 = runs.iter().map(|r| r.distance[0]).sum::<f64>() / 3.0;
    assert!((s.distance_mean[0] - mean0).abs() < 1e-12);
    assert_eq!(s.cycles_max[3], runs.iter().map(|r| r.cycles[3]).max().unwrap());
    let text = crate::report::to_json(&doc);
    assert_eq!(CampaignDoc::from_json(&text).unwrap(), doc);
    assert!(CampaignDoc::new(c, runs[..1].to_vec()).partial);
}

fn small_feedback() -> CampaignConfig {
    let mut c = small().with_policy(PolicyKind::Feedback);
    c.extra_terrains = vec![Terrain::three_steps(0.01).unwrap(), Terrain::three_steps(0.02).unwrap()];
    c
}

#[test]
fn feedback_runs_replay_their_greedy_distance_from_the_file() {
    let c = small_feedback();
    c.validate().unwrap();
    assert_eq!(c.learner.bins, default_bins());
    let runs: Vec<_> = (0..2).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
    assert_eq!(runs[1], run_one(&c, 1, &|| {}, &|| false).unwrap().unwrap());
    // The table has one row per state; terrains were drawn per episode, from all three.
    assert_eq!(runs[0].q.len(), 80);
    assert_eq!(runs[0].terrain_index.len(), 4);
    let all: Vec<usize> = runs.iter().flat_map(|r| r.terrain_index.clone()).collect();
    assert!(all.iter().all(|&t| t < 3) && all.iter().any(|&t| t != all[0]), "{all:?}");
    // Through the file: the chosen run's table, played greedily, goes its recorded distance.
    let doc = CampaignDoc::from_json(&crate::report::to_json(&CampaignDoc::new(c.clone(), runs.clone()))).unwrap();
    let (run, learner) = doc.feedback_policy(None).unwrap();
    let g = runs[run].greedy.clone().unwrap();
    assert!(runs.iter().all(|r| r.greedy.as_ref().unwrap().distance <= g.distance));
    let robot = Robot::new(c.robot.clone()).unwrap();
    let mut greedy = crate::policy::Greedy::new(learner);
    let res =
        crate::policy::play(&mut greedy, &robot, &c.terrain, &c.start, &SimOptions::default(), usize::MAX).unwrap();
    assert_eq!((res.outcome.distance, res.outcome.cycles_completed), (g.distance, g.cycles));
    assert!(doc.feedback_policy(Some(7)).unwrap_err().to_string().contains("run = 7"));
    // A hopper.campaign/4 file: the learner's max_steps and the greedy play's steps, but the
    // runs' cycles as they are; read, checked by its digests over those keys, written back.
    let mut v4 = doc.clone();
    v4.schema = CAMPAIGN_SCHEMA_V4.into();
    v4.config_digest = super::digest_in(&v4.config, CAMPAIGN_SCHEMA_V4);
    for r in &mut v4.runs {
        r.digest = super::digest_in(&RunResult { digest: String::new(), ..r.clone() }, CAMPAIGN_SCHEMA_V4);
    }
    let text = v4.to_json();
    assert!(text.contains("\"max_steps\":8") && text.contains("\"cycles\":[") && !text.contains("\"max_cycles\""));
    let greedy = format!("\"greedy\":{{\"distance\":{},\"steps\":{},", g.distance, g.cycles);
    assert!(text.contains(&greedy), "{text}");
    assert_eq!(CampaignDoc::read(&text, CampaignUse::Resume).unwrap().to_json(), text);
    let edited =
        text.replacen(&greedy, &format!("\"greedy\":{{\"distance\":{},\"steps\":{},", g.distance, g.cycles + 1), 1);
    let e = CampaignDoc::read(&edited, CampaignUse::Replay).unwrap_err().to_string();
    assert!(e.contains("digest"), "{e}");
}

#[test]
fn open_loop_files_do_not_change_and_refuse_bins() {
    let c = small();
    let json = serde_json::to_string(&c).unwrap();
    assert!(!json.contains("policy") && !json.contains("bins") && !json.contains("extra_terrains"), "{json}");
    let run = run_one(&c, 0, &|| {}, &|| false).unwrap().unwrap();
    let json = serde_json::to_string(&run).unwrap();
    assert!(!json.contains("greedy") && !json.contains("terrain_index"), "{json}");
    let mut bad = c.clone();
    bad.learner.bins = default_bins();
    assert!(bad.validate().unwrap_err().to_string().contains("bins = 3 bins is invalid"));
    let mut bad = small_feedback();
    bad.learner.bins[0].edges = vec![0.3, 0.1];
    assert!(bad.validate().unwrap_err().to_string().contains("bins[0].edges[1] = 0.1"));
    assert!(CampaignDoc::new(c, vec![run]).feedback_policy(None).is_err());
}

#[test]
fn a_file_is_read_only_as_far_as_its_digests_vouch() {
    let c = small();
    let runs: Vec<_> = (0..2).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
    let text = crate::report::to_json(&CampaignDoc::new(c.clone(), runs));
    let doc = CampaignDoc::read(&text, CampaignUse::Resume).unwrap();
    assert_eq!(doc.config_digest, c.compute_digest());
    // An edited config, with its runs untouched, is refused for every use.
    let edited = text.replacen("\"seed\":0", "\"seed\":5", 1);
    assert_ne!(edited, text);
    for purpose in [CampaignUse::Replay, CampaignUse::Resume] {
        let e = CampaignDoc::read(&edited, purpose).unwrap_err().to_string();
        assert!(e.contains("config_digest"), "{e}");
    }
    // The older tag without a config digest (its keys and run digests as that revision has
    // them): replayed, written back in its own bytes, never resumed.
    let mut old = CampaignDoc::read(&text, CampaignUse::Replay).unwrap();
    old.schema = CAMPAIGN_SCHEMA_V1.into();
    old.config_digest.clear();
    for r in &mut old.runs {
        r.digest = super::digest_in(&RunResult { digest: String::new(), ..r.clone() }, CAMPAIGN_SCHEMA_V1);
    }
    let old = old.to_json();
    assert!(old.contains("\"steps\":[") && !old.contains("\"cycles\":"), "{old}");
    assert_eq!(CampaignDoc::read(&old, CampaignUse::Replay).unwrap().to_json(), old);
    let e = CampaignDoc::read(&old, CampaignUse::Resume).unwrap_err().to_string();
    assert!(e.contains(CAMPAIGN_SCHEMA_V1) && e.contains("not resumed"), "{e}");
}

#[test]
fn runs_made_elsewhere_make_the_same_document_and_bad_ones_are_named() {
    let c = small();
    let runs: Vec<_> = (0..3).map(|i| run_one(&c, i, &|| {}, &|| false).unwrap().unwrap()).collect();
    let shuffled = vec![runs[2].clone(), runs[0].clone(), runs[1].clone()];
    let doc = CampaignDoc::from_runs(c.clone(), shuffled).unwrap();
    assert_eq!(doc, CampaignDoc::new(c.clone(), runs.clone()));
    doc.validate().unwrap();
    let twice = CampaignDoc::from_runs(c.clone(), vec![runs[1].clone(), runs[1].clone()]).unwrap_err();
    assert!(twice.to_string().contains("runs[1] = run 1: appears twice"), "{twice}");
    let mut edited = runs[0].clone();
    edited.distance[0] += 1.0;
    let e = CampaignDoc::from_runs(c.clone(), vec![runs[1].clone(), edited]).unwrap_err().to_string();
    assert!(e.contains("runs[1]") && e.contains("digest"), "{e}");
    // The replayed policy is the best run's best episode, or the one asked for.
    let best = doc.summary.as_ref().unwrap().best_run;
    assert_eq!(doc.best_policy(None).unwrap(), (best, &runs[best].best));
    assert_eq!(doc.best_policy(Some(2)).unwrap(), (2, &runs[2].best));
}
