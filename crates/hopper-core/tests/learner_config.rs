//! The learner's settings are checked at the edges of their stated ranges.

use hopper_core::learn::LearnerConfig;

fn config(edit: impl FnOnce(&mut LearnerConfig)) -> LearnerConfig {
    let mut c = LearnerConfig::default();
    edit(&mut c);
    c
}

#[test]
fn each_range_includes_its_closed_ends_and_excludes_its_open_ones() {
    // At most 255 actions, each in (0, 100] Hz; max_cycles in 1..=100000.
    assert!(config(|c| c.actions_hz = vec![2.0; 255]).validate().is_ok());
    assert!(config(|c| c.actions_hz = vec![2.0; 256]).validate().is_err());
    assert!(config(|c| c.actions_hz = vec![100.0]).validate().is_ok());
    let e = config(|c| c.actions_hz = vec![1.0, 0.0]).validate().unwrap_err().to_string();
    assert!(e.contains("actions_hz[1]"), "{e}");
    assert!(config(|c| c.max_cycles = 100_000).validate().is_ok());
    let e = config(|c| c.max_cycles = 100_001).validate().unwrap_err().to_string();
    assert!(e.contains("max_cycles"), "{e}");
    assert!(config(|c| c.max_cycles = 1).validate().is_ok());
}
