//! The rooms' import rule (issue 8): domain modules compute, `render`
//! draws, `output` writes. Nothing below render imports render or output.
//! No import cycles: neither between the top-level modules nor between the
//! sub-modules of any module (issue 29: the optimiser's three layers;
//! `KNOWN_CYCLES`, empty now, lists any that remain).

use std::path::{Path, PathBuf};

/// Modules that must not reach up to render or output.
const DOMAIN: &[&str] = &[
    "src/scene",
    "src/map",
    "src/grid",
    "src/visibility",
    "src/layers",
    "src/measures",
    "src/gpu",
    "src/robot",
    "src/graph",
    "src/planner",
    "src/optimize",
    "src/live",
    "src/route",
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

/// The top-level module a source file belongs to (`src/gpu/call.rs` ->
/// `gpu`, `src/engine.rs` -> `engine`); `None` for the binary and lib.rs.
fn module_of(rel: &str) -> Option<String> {
    let rest = rel.strip_prefix("src/")?;
    let top = rest.split('/').next()?.trim_end_matches(".rs");
    (!matches!(top, "cli" | "main" | "lib")).then(|| top.to_string())
}

/// `crate::NAME` references of a file's non-test code, comments dropped.
fn crate_refs(text: &str) -> Vec<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let mut out = Vec::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or("");
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + "crate::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.push(name);
        }
    }
    out
}

#[test]
fn top_level_modules_import_no_cycle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    let mut deps: std::collections::BTreeMap<String, std::collections::BTreeSet<String>> =
        Default::default();
    for f in &files {
        let rel = f
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let Some(m) = module_of(&rel) else { continue };
        let refs = crate_refs(&std::fs::read_to_string(f).unwrap());
        let entry = deps.entry(m.clone()).or_default();
        entry.extend(refs.into_iter().filter(|r| *r != m));
    }
    assert!(deps.len() >= 15, "found only {:?}", deps.keys());
    if let Some(cycle) = find_cycle(&deps) {
        panic!("import cycle between modules: {}", cycle.join(" -> "));
    }
}

/// Modules whose sub-modules still import each other in a cycle, each with
/// the cycle it holds, known and owned elsewhere: the check below skips
/// them (and fails when one of them no longer has a cycle, so that the
/// list only shrinks). `optimize` is not on it: its three layers (what a
/// placement scores, how a search moves, what a sweep runs and saves)
/// import downward only.
const KNOWN_CYCLES: &[(&str, &str)] = &[];

/// The module path of a source file under src/ (`src/optimize/ga.rs` ->
/// [optimize, ga], `src/gpu/mod.rs` -> [gpu]).
fn module_path(rel: &str) -> Vec<String> {
    let rest = rel.strip_prefix("src/").unwrap_or(rel);
    let mut parts: Vec<String> = rest.split('/').map(str::to_string).collect();
    let last = parts.pop().unwrap_or_default();
    let stem = last.trim_end_matches(".rs");
    if stem != "mod" && stem != "lib" && stem != "main" {
        parts.push(stem.to_string());
    }
    parts
}

/// The module paths a file of module `me` names in
/// its non-test code, comments dropped: `crate::a::b`, `super::a`,
/// `super::super::a`, `self::a`, and the first names of a brace group
/// (`super::{a, b::c}`), each as an absolute path.
fn named_paths(text: &str, me: &[String]) -> Vec<Vec<String>> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or("");
        let bytes = line.as_bytes();
        let mut i = 0;
        while i < line.len() {
            let rest = &line[i..];
            let starts = ["crate::", "super::", "self::"]
                .iter()
                .find(|p| rest.starts_with(**p));
            let word_start = i == 0
                || !(bytes[i - 1].is_ascii_alphanumeric()
                    || bytes[i - 1] == b'_'
                    || bytes[i - 1] == b':');
            let Some(p) = starts.filter(|_| word_start) else {
                i += 1;
                continue;
            };
            // The module the path starts from: `self` is the file's own
            // module (a mod.rs's: its folder), `super` the one above it.
            let mut t: Vec<String> = match *p {
                "crate::" => Vec::new(),
                "self::" => me.to_vec(),
                _ => me[..me.len().saturating_sub(1)].to_vec(),
            };
            let mut r = &rest[p.len()..];
            while let Some(next) = r.strip_prefix("super::") {
                t.pop();
                r = next;
            }
            // Then names joined by `::`, perhaps ending in a brace group.
            let mut group = None;
            loop {
                if let Some(g) = r.strip_prefix('{') {
                    group = Some(g.split('}').next().unwrap_or(""));
                    break;
                }
                let name = ident(r);
                if name.is_empty() {
                    break;
                }
                r = &r[name.len()..];
                t.push(name);
                match r.strip_prefix("::") {
                    Some(next) => r = next,
                    None => break,
                }
            }
            i = line.len() - r.len();
            match group {
                Some(inner) => {
                    for item in inner.split(',') {
                        let name = ident(item.trim());
                        if !name.is_empty() {
                            let mut u = t.clone();
                            u.push(name);
                            out.push(u);
                        }
                    }
                }
                None => out.push(t),
            }
        }
    }
    out
}

/// For every module with sub-modules, which sub-module imports which
/// (module path -> sub-module -> the sub-modules it names).
type SubDeps = std::collections::BTreeMap<
    String,
    std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
>;

fn sub_module_deps(root: &Path) -> SubDeps {
    let mut files = Vec::new();
    rust_files(&root.join("src"), &mut files);
    let is_module = |path: &[String]| {
        let dir = root.join("src").join(path.join("/"));
        dir.is_dir() || dir.with_extension("rs").is_file()
    };
    let mut deps = SubDeps::new();
    for f in &files {
        let rel = f
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if rel.starts_with("src/cli/") || rel == "src/main.rs" || rel == "src/lib.rs" {
            continue;
        }
        let me = module_path(&rel);
        for t in named_paths(&std::fs::read_to_string(f).unwrap(), &me) {
            // The deepest module both lie in, and the sub-modules of it
            // that the file and the target are in.
            let common = me.iter().zip(&t).take_while(|(a, b)| a == b).count();
            if common == 0 || common >= me.len() || common >= t.len() {
                continue;
            }
            let parent = &me[..common];
            if !is_module(&t[..=common]) {
                continue;
            }
            deps.entry(parent.join("::"))
                .or_default()
                .entry(me[common].clone())
                .or_default()
                .insert(t[common].clone());
        }
    }
    deps
}

/// A cycle in `deps` (depth-first search for a back edge), if any.
fn find_cycle(
    deps: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
) -> Option<Vec<String>> {
    fn visit(
        m: &str,
        deps: &std::collections::BTreeMap<String, std::collections::BTreeSet<String>>,
        state: &mut std::collections::HashMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(m.to_string(), 1);
        stack.push(m.to_string());
        for d in deps.get(m).into_iter().flatten() {
            match state.get(d.as_str()) {
                Some(1) => {
                    let i = stack.iter().position(|s| s == d).unwrap();
                    let mut c = stack[i..].to_vec();
                    c.push(d.clone());
                    return Some(c);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(d, deps, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(m.to_string(), 2);
        None
    }
    let mut state = std::collections::HashMap::new();
    for m in deps.keys() {
        if !state.contains_key(m.as_str())
            && let Some(c) = visit(m, deps, &mut state, &mut Vec::new())
        {
            return Some(c);
        }
    }
    None
}

#[test]
fn sub_modules_import_no_cycle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let deps = sub_module_deps(root);
    for m in ["optimize", "gpu", "scene", "visibility"] {
        assert!(
            deps.get(m).is_some_and(|d| d.len() >= 3),
            "the check sees too few imports inside {m}: {:?}",
            deps.get(m)
        );
    }
    let mut bad = Vec::new();
    for (module, d) in &deps {
        let known = KNOWN_CYCLES.iter().find(|(m, _)| m == module);
        match (find_cycle(d), known) {
            (Some(c), None) => bad.push(format!(
                "{module}: import cycle between its sub-modules: {}",
                c.join(" -> ")
            )),
            (None, Some((_, was))) => bad.push(format!(
                "{module}: no cycle left ({was} was listed): take it off KNOWN_CYCLES"
            )),
            _ => {}
        }
    }
    assert!(KNOWN_CYCLES.iter().all(|(m, _)| *m != "optimize"));
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The path resolution the check relies on.
#[test]
fn the_cycle_check_reads_super_crate_and_brace_paths() {
    let me: Vec<String> = ["optimize", "search", "ga"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let text = "use super::moves::step;\nuse super::super::score::{evaluator::Job, held};\nuse crate::optimize::sweep::run; // super::nope\nlet x = self::inner::f();\n#[cfg(test)]\nuse super::tests_only;\n";
    let got: Vec<String> = named_paths(text, &me)
        .iter()
        .map(|p| p.join("::"))
        .collect();
    assert_eq!(
        got,
        [
            "optimize::search::moves::step",
            "optimize::score::evaluator",
            "optimize::score::held",
            "optimize::sweep::run",
            "optimize::search::ga::inner::f",
        ]
    );
    let mut d: std::collections::BTreeMap<String, std::collections::BTreeSet<String>> =
        Default::default();
    d.entry("a".into()).or_default().insert("b".into());
    d.entry("b".into()).or_default().insert("c".into());
    assert_eq!(find_cycle(&d), None);
    d.entry("c".into()).or_default().insert("a".into());
    assert_eq!(find_cycle(&d).map(|c| c.len()), Some(4));
}
