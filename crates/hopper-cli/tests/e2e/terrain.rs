//! `hopper terrain random`.

use super::*;

use hopper_core::terrain::{RandomKind, RandomTerrain};
use hopper_core::Terrain;

#[test]
fn random_terrain_file_is_the_generator_s_terrain_and_simulates() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["terrain", "random", "--seed", "11", "--kind", "pits", "--count", "4", "--max-height", "0.04"];
    let o = hopper(dir.path(), &[&args[..], &["--out", "a.toml"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.path().join("a.toml")).unwrap();
    let read = Terrain::from_toml_str(&text).unwrap();
    let spec = RandomTerrain { kind: RandomKind::Pits, count: 4, max_height: 0.04, ..Default::default() };
    assert_eq!(read, spec.generate(11).unwrap(), "the file must read back as the generator's terrain");
    assert_eq!(read.edges.len(), 8, "four pits, two edges each");
    // Same flags, same bytes; another seed, another terrain.
    let o = hopper(dir.path(), &[&args[..], &["--out", "b.toml"]].concat());
    assert!(o.status.success());
    assert_eq!(text, std::fs::read_to_string(dir.path().join("b.toml")).unwrap());
    let o = hopper(dir.path(), &["terrain", "random", "--seed", "12", "--kind", "pits", "--out", "c.toml"]);
    assert!(o.status.success());
    assert_ne!(text, std::fs::read_to_string(dir.path().join("c.toml")).unwrap());
    // The file is a terrain the other commands take.
    let o =
        hopper(dir.path(), &["simulate", "--terrain", "a.toml", "--omega", "2.7", "--cycles", "5", "--out", "s.json"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn paper_steps_is_the_fig7_course() {
    let dir = tempfile::tempdir().unwrap();
    let o = hopper(dir.path(), &["terrain", "random", "--kind", "paper-steps", "--height", "-0.03", "--out", "p.toml"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = Terrain::from_toml_str(&std::fs::read_to_string(dir.path().join("p.toml")).unwrap()).unwrap();
    assert_eq!(read, Terrain::three_steps(-0.03).unwrap());
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    for (flag, value, needle) in [
        ("--kind", "hills", "--kind = \"hills\""),
        ("--max-height", "0.5", "--max-height = 0.5"),
        ("--min-gap", "0", "--min-gap = 0"),
        ("--count", "0", "--count = 0"),
    ] {
        let o = hopper(dir.path(), &["terrain", "random", flag, value, "--out", "t.toml"]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        assert!(stderr(&o).contains(needle), "{flag}: {}", stderr(&o));
        assert!(!dir.path().join("t.toml").exists());
    }
    let o = hopper(dir.path(), &["terrain", "random", "--out", "no/such/dir/t.toml"]);
    assert_eq!(o.status.code(), Some(2));
}

/// A terrain file of the binary from before the level changes were named edges
/// (`fixtures/terrain-random.toml`, `[[step]]` tables) is the same terrain as the one the
/// current binary writes for the same flags (`[[edge]]` tables), and simulates the same.
#[test]
fn a_terrain_file_of_step_tables_is_read_as_its_edges() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let old = std::fs::read_to_string(fixtures().join("terrain-random.toml")).unwrap();
    std::fs::write(d.join("old.toml"), &old).unwrap();
    let o = hopper(d, &["terrain", "random", "--seed", "7", "--kind", "mixed", "--out", "old.toml"]);
    assert!(o.status.success(), "a file of step tables is a terrain: replaced without --force: {}", stderr(&o));
    let new = std::fs::read_to_string(d.join("old.toml")).unwrap();
    assert!(old.contains("[[step]]") && !new.contains("[[step]]"));
    assert_eq!(new, old.replace("[[step]]", "[[edge]]"));
    std::fs::write(d.join("old.toml"), &old).unwrap();
    std::fs::write(d.join("new.toml"), &new).unwrap();
    for name in ["old", "new"] {
        let args = ["simulate", "--terrain", &format!("{name}.toml"), "--omega", "2.7", "--cycles", "4"];
        let o = hopper(d, &[&args[..], &["--out", &format!("{name}.json")]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(read_json(&d.join("old.json")), read_json(&d.join("new.json")));
}
