//! The rooms' import rule (issue 8): domain modules compute, `render`
//! draws, `output` writes. Nothing below render imports render or output.

use std::path::{Path, PathBuf};

/// Modules that must not reach up to render or output.
const DOMAIN: &[&str] = &[
    "src/scene",
    "src/grid",
    "src/visibility",
    "src/layers",
    "src/measures",
    "src/gpu",
    "src/robot",
    "src/graph",
    "src/planner",
    "src/optimize",
    "src/engine.rs",
    "src/geometry.rs",
    "src/pose.rs",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    if dir.is_file() {
        out.push(dir.to_path_buf());
        return;
    }
    for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn domain_modules_import_neither_render_nor_output() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in DOMAIN {
        rust_files(&root.join(d), &mut files);
    }
    assert!(files.len() >= 8, "found only {files:?}");
    let mut bad = Vec::new();
    for f in &files {
        let rel = f
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            if ["crate::render", "crate::output"]
                .iter()
                .any(|m| line.contains(m))
            {
                bad.push(format!("{rel}:{}: {}", n + 1, line.trim()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "domain code reaches up:\n{}",
        bad.join("\n")
    );
}

#[test]
fn render_writes_no_file() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src/render"), &mut files);
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for word in ["std::fs", "crate::output", "File::create"] {
            assert!(!text.contains(word), "{} uses {word}", f.display());
        }
    }
}
