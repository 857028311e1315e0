//! Tidy checks of the repository's conventions (docs/architecture.md, "Conventions"), in the
//! manner of rust-analyzer's `tidy.rs`: every Rust file opens with a `//!` module doc; code and
//! docs carry no history (no "session", no issue numbers, no references to a spec file outside
//! the repository); every module file is named in docs/architecture.md; a TODO or FIXME says
//! why; the modules of each crate form layers (no cycle of `crate::` uses).

use std::path::{Path, PathBuf};

/// The repository root (this crate lives in `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// Files under `dir` (recursively) whose names end with one of `suffixes`, skipping build output
/// and hidden directories.
fn files(dir: &Path, suffixes: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if path.is_dir() {
            if name.starts_with('.') || name == "target" || name == "out" || name == "fuzz_corpus" {
                continue;
            }
            files(&path, suffixes, out);
        } else if suffixes.iter().any(|s| name.ends_with(s)) {
            out.push(path);
        }
    }
}

/// The Rust files, without this one (whose patterns would match themselves).
fn sources() -> Vec<PathBuf> {
    let root = root();
    let mut out = Vec::new();
    for dir in ["crates", "xtask", "tests"] {
        files(&root.join(dir), &[".rs"], &mut out);
    }
    out.retain(|p| !p.ends_with("tests/tests/tidy.rs"));
    out.sort();
    out
}

fn texts() -> Vec<PathBuf> {
    let root = root();
    let mut out = sources();
    for dir in ["docs", "crates", "xtask", "tests", "data"] {
        files(&root.join(dir), &[".md", ".toml", ".py", ".sh"], &mut out);
    }
    out.push(root.join("README.md"));
    out.push(root.join("Cargo.toml"));
    out.sort();
    out.dedup();
    out
}

fn relative(path: &Path) -> String {
    path.strip_prefix(root()).unwrap_or(path).display().to_string()
}

/// Words that mark history or a document outside the repository, as they would appear in text.
/// Built from pieces so that this file does not trip its own check.
fn forbidden() -> Vec<(String, &'static str)> {
    vec![
        (["ses", "sion "].concat(), "a session number (history belongs in git)"),
        (["Ses", "sion "].concat(), "a session number (history belongs in git)"),
        (["SP", "EC §"].concat(), "a reference to a spec outside the repository (cite the paper)"),
        (["SP", "EC.md"].concat(), "a reference to a spec outside the repository (cite the paper)"),
    ]
}

/// The word for a tracker entry followed by a number, with a space, a hyphen or `#` between.
fn issue_number(line: &str) -> bool {
    let lower = line.to_lowercase();
    let word = ["iss", "ue"].concat();
    lower.match_indices(&word).any(|(i, _)| {
        let rest = lower[i + word.len()..].trim_start_matches([' ', '-', '#']);
        rest.starts_with(|c: char| c.is_ascii_digit())
    })
}

#[test]
fn every_rust_file_opens_with_a_module_doc() {
    let bad: Vec<String> = sources()
        .into_iter()
        .filter(|p| std::fs::read_to_string(p).map_or(true, |t| !t.trim_start().starts_with("//!")))
        .map(|p| relative(&p))
        .collect();
    assert!(bad.is_empty(), "files without a `//!` first line: {bad:?}");
}

#[test]
fn code_and_docs_carry_no_history_and_no_outside_spec() {
    let mut bad = Vec::new();
    for path in texts() {
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        for (n, line) in text.lines().enumerate() {
            for (word, why) in forbidden() {
                if line.contains(&word) {
                    bad.push(format!("{}:{}: {why}: {}", relative(&path), n + 1, line.trim()));
                }
            }
            if issue_number(line) {
                bad.push(format!(
                    "{}:{}: an issue number (history belongs in git): {}",
                    relative(&path),
                    n + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(bad.is_empty(), "{} lines:\n{}", bad.len(), bad.join("\n"));
}

#[test]
fn every_module_file_is_named_in_the_architecture_doc() {
    let doc = std::fs::read_to_string(root().join("docs/architecture.md")).expect("docs/architecture.md");
    let bad: Vec<String> = sources()
        .into_iter()
        .filter(|p| {
            let r = relative(p);
            r.starts_with("crates/") && r.contains("/src/")
        })
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            !matches!(name.as_str(), "lib.rs" | "main.rs" | "mod.rs") && !doc.contains(&name)
        })
        .map(|p| relative(&p))
        .collect();
    assert!(bad.is_empty(), "module files that docs/architecture.md does not name: {bad:?}");
}

#[test]
fn a_todo_says_why() {
    let mut bad = Vec::new();
    for path in sources() {
        let Ok(text) = std::fs::read_to_string(&path) else { continue };
        for (n, line) in text.lines().enumerate() {
            for tag in [["TO", "DO"].concat(), ["FIX", "ME"].concat()] {
                if let Some(i) = line.find(&tag) {
                    let rest = line[i + tag.len()..].trim_start_matches([':', '(', ' ']);
                    if rest.len() < 10 {
                        bad.push(format!("{}:{}: {}", relative(&path), n + 1, line.trim()));
                    }
                }
            }
        }
    }
    assert!(bad.is_empty(), "a TODO or FIXME without its reason: {bad:?}");
}

#[test]
fn the_issue_number_pattern_is_recognised() {
    let w = ["iss", "ue"].concat();
    assert!(issue_number(&format!("the target of {w} 4: errs")));
    assert!(issue_number(&format!("({w}-4 test)")));
    assert!(issue_number(&format!("{w} #12")));
    assert!(!issue_number(&format!("a known {w} with walls")));
    assert!(!issue_number(&format!("{w}s of 2006")));
}

/// The top-level modules of a crate's `src/` and, for each, the modules of the same crate it
/// names as `crate::NAME` outside comments and its `#[cfg(test)]` module.
fn module_uses(src: &Path) -> std::collections::BTreeMap<String, std::collections::BTreeSet<String>> {
    let mut files = Vec::new();
    self::files(src, &[".rs"], &mut files);
    let top = |p: &Path| {
        let r = p.strip_prefix(src).unwrap();
        let first = r.components().next().unwrap().as_os_str().to_string_lossy().into_owned();
        first.trim_end_matches(".rs").to_owned()
    };
    let mut uses: std::collections::BTreeMap<String, std::collections::BTreeSet<String>> = Default::default();
    for p in &files {
        let name = top(p);
        if name == "lib" || name == "main" {
            continue;
        }
        let text = std::fs::read_to_string(p).unwrap_or_default();
        let code = text.split("#[cfg(test)]\nmod tests").next().unwrap_or("");
        let entry = uses.entry(name.clone()).or_default();
        for line in code.lines() {
            let line = line.split("//").next().unwrap_or("");
            for (i, _) in line.match_indices("crate::") {
                let used: String =
                    line[i + 7..].chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
                if used != name {
                    entry.insert(used);
                }
            }
        }
    }
    let names: std::collections::BTreeSet<String> = uses.keys().cloned().collect();
    for v in uses.values_mut() {
        v.retain(|u| names.contains(u));
    }
    uses
}

#[test]
fn the_modules_of_every_crate_form_layers() {
    let mut bad = Vec::new();
    let Ok(crates) = std::fs::read_dir(root().join("crates")) else { panic!("crates/") };
    for c in crates.flatten() {
        let src = c.path().join("src");
        let uses = module_uses(&src);
        // depth-first search for a cycle; report the first one found per crate
        fn visit(
            n: &str,
            uses: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
            stack: &mut Vec<String>,
            done: &mut std::collections::BTreeSet<String>,
        ) -> Option<Vec<String>> {
            if let Some(i) = stack.iter().position(|s| s == n) {
                let mut cycle = stack[i..].to_vec();
                cycle.push(n.to_owned());
                return Some(cycle);
            }
            if done.contains(n) {
                return None;
            }
            stack.push(n.to_owned());
            for u in uses.get(n).into_iter().flatten() {
                if let Some(c) = visit(u, uses, stack, done) {
                    return Some(c);
                }
            }
            stack.pop();
            done.insert(n.to_owned());
            None
        }
        let mut done = Default::default();
        for n in uses.keys() {
            if let Some(cycle) = visit(n, &uses, &mut Vec::new(), &mut done) {
                bad.push(format!("{}: {}", relative(&src), cycle.join(" → ")));
                break;
            }
        }
    }
    assert!(bad.is_empty(), "module cycles (each crate's modules should form the layers its lib.rs states): {bad:?}");
}

#[test]
fn the_layer_check_finds_a_cycle() {
    let dir = std::env::temp_dir().join(format!("granseg-tidy-cycle-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("b")).unwrap();
    std::fs::write(dir.join("a.rs"), "//! a\nuse crate::b::X;\n").unwrap();
    std::fs::write(dir.join("b/mod.rs"), "//! b\npub struct X;\n// crate::c in a comment\n").unwrap();
    std::fs::write(dir.join("b/inner.rs"), "//! b's part\nfn f() { crate::a::g() }\n").unwrap();
    let uses = module_uses(&dir);
    assert_eq!(uses["a"].iter().collect::<Vec<_>>(), ["b"]);
    assert_eq!(uses["b"].iter().collect::<Vec<_>>(), ["a"]);
    let _ = std::fs::remove_dir_all(&dir);
}
