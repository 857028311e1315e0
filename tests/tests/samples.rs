//! Every sample config in `data/samples/` parses, validates, can be placed, and produces the
//! particle counts that `docs/samples.md` states.

use std::collections::BTreeMap;
use std::path::Path;

use granseg_physics::{RunConfig, init};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

/// file name → (N_L, N_S) from the table in docs/samples.md.
fn documented() -> BTreeMap<String, (usize, usize)> {
    let text = std::fs::read_to_string(root().join("docs/samples.md")).unwrap();
    text.lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let name = cells[1].trim_matches('`').to_string();
            (name, (cells[3].parse().unwrap(), cells[4].parse().unwrap()))
        })
        .collect()
}

#[test]
fn sample_configs_match_the_documented_counts_and_can_be_placed() {
    let documented = documented();
    let mut seen = Vec::new();
    for entry in std::fs::read_dir(root().join("data/samples")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let (_, v) = RunConfig::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let counts = (v.sample.n_large, v.sample.n_small);
        println!("{name}: {counts:?}");
        assert_eq!(documented.get(&name), Some(&counts), "{name}: counts {counts:?} vs docs/samples.md");
        let placed = init::place(&v).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(placed.len(), counts.0 + counts.1);
        seen.push(name);
    }
    seen.sort();
    let listed: Vec<String> = documented.keys().cloned().collect();
    assert_eq!(seen, listed, "docs/samples.md lists exactly the files in data/samples");
}
