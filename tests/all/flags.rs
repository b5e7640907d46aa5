//! Library parameters and the flags that set them: the command line names a
//! refused parameter by its flag (`cli::flag_of`), found among the flags'
//! definitions by the field that bears the library's name for it, so every
//! name the library refuses a value under must be the name of a flag's
//! field, or be one that no flag sets (listed here, with why). A library
//! parameter given a flag under another field name fails here instead of
//! reaching the user under its library name.

use crate::common::bin;
use std::collections::BTreeSet;
use std::path::Path;

/// Parameter names no flag sets: the GPU engine's and the evaluator's
/// arguments (a caller's mistake, not a user's), the region graph's size,
/// and the scene file's `[workspace] dxf_resolution` and `[[mount_zone]]`s.
const NOT_FLAGS: &[&str] = &[
    "children",
    "counts",
    "device fitness",
    "dxf_resolution",
    "env",
    "fps",
    "grid",
    "mount_zone",
    "regions",
];

/// The `.rs` files under `dir`, with their text.
fn sources(dir: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(sources(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push((
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            ));
        }
    }
    out
}

/// The string literals that follow `marker` (spaces and line breaks
/// between), in `text`.
fn names_after(text: &str, marker: &str) -> Vec<String> {
    text.match_indices(marker)
        .filter_map(|(i, _)| {
            let rest = text[i + marker.len()..].trim_start();
            let rest = rest.strip_prefix('"')?;
            Some(rest[..rest.find('"')?].to_string())
        })
        .collect()
}

#[test]
fn every_parameter_the_library_refuses_is_a_flags_field_or_listed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let all = sources(&root);
    let mut names = BTreeSet::new();
    for (_, text) in &all {
        for marker in ["Error::parameter(", "name:", "Given::overriding("] {
            if marker == "name:" {
                // `Error::Parameter { name: "..." }` only.
                for (i, _) in text.match_indices("Error::Parameter {") {
                    names.extend(names_after(&text[i..(i + 120).min(text.len())], "name:"));
                }
                continue;
            }
            names.extend(names_after(text, marker));
        }
    }
    assert!(names.len() >= 20, "too few names found: {names:?}");
    // The flags' fields: `pub NAME:` after an `#[arg(` attribute in src/cli.
    let fields: BTreeSet<String> = (all.iter())
        .filter(|(p, _)| p.contains("/cli/"))
        .flat_map(|(_, text)| {
            let lines: Vec<&str> = text.lines().collect();
            (1..lines.len())
                .filter(|&i| lines[i - 1].trim_start().starts_with("#[arg("))
                .filter_map(|i| {
                    let l = lines[i].trim_start().strip_prefix("pub ")?;
                    Some(l[..l.find(':')?].to_string())
                })
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(
        fields.contains("theta_step_deg") && fields.contains("budget"),
        "{fields:?}"
    );
    let missing: Vec<&String> = (names.iter())
        .filter(|n| !fields.contains(*n) && !NOT_FLAGS.contains(&n.as_str()))
        .collect();
    assert!(
        missing.is_empty(),
        "library parameters with no flag's field of that name (name the flag's field after the parameter, or list it in NOT_FLAGS): {missing:?}"
    );
    let stale: Vec<&&str> = NOT_FLAGS.iter().filter(|n| !names.contains(**n)).collect();
    assert!(
        stale.is_empty(),
        "listed but no longer a parameter: {stale:?}"
    );
}

/// A refusal under a parameter's library name reaches the user under its
/// flag: `--candidate-spacing` and `--search` were missing from the table
/// made by hand before, and reported as `candidate_spacing` and `search`.
#[test]
fn refused_values_are_named_by_their_flags() {
    let tmp = tempfile::tempdir().unwrap();
    for (args, flag) in [
        (&["--candidate-spacing", "0"][..], "--candidate-spacing 0:"),
        (&["--theta-step", "7"][..], "--theta-step 7:"),
        (
            &["--search", "lattice", "--objective", "cost"][..],
            "--search lattice:",
        ),
    ] {
        let out = bin()
            .args(["optimize", "--quiet", "--landmarks", "2", "--budget", "10"])
            .args(args)
            .arg("--out")
            .arg(tmp.path().join("out"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("error: {flag}")), "{args:?}: {err}");
    }
}
