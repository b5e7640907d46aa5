//! The docs against the code (issue 28): what README.md and docs/DESIGN.md
//! tell a user is what the binary does. Each check reads the text a user
//! reads (the README's sections, DESIGN's lines, the binary's `--help`) and
//! compares it with what the code defines, so that a flag, an exit code, a
//! column or a version added to one and not the other fails here.

use crate::common::bin;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn read(rel: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The text with every run of whitespace made one space (so that a phrase
/// wrapped over lines is found whole).
fn flat(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The number right after the first `prefix` in `text`.
fn number_after(text: &str, prefix: &str) -> Option<u64> {
    let rest = &text[text.find(prefix)? + prefix.len()..];
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse().ok()
}

/// `--name` tokens of a text: `--`, a lower-case letter, then letters,
/// digits and dashes; not inside a longer word (`a--b`, `---`).
fn flags_in(text: &str) -> Vec<String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i + 2 < b.len() {
        let starts = b[i] == b'-'
            && b[i + 1] == b'-'
            && b[i + 2].is_ascii_lowercase()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'-'));
        if starts {
            let end = (i + 2..b.len())
                .find(|&j| !(b[j].is_ascii_alphanumeric() || b[j] == b'-'))
                .unwrap_or(b.len());
            out.push(text[i..end].trim_end_matches('-').to_string());
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// The text a `locspace-gpu ARGS` run prints (it must succeed).
fn help_of(args: &[&str]) -> String {
    let o = bin().args(args).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "locspace-gpu {args:?}");
    String::from_utf8(o.stdout).unwrap()
}

/// What a `--help` text defines: the long flag of each option line (a line
/// at most 6 columns in that starts with `-`: `  -h, --help`,
/// `      --out <OUT>`), with the text of its description, and the visible
/// aliases (`[alias: --export]`, `[aliases: ...]`).
struct Help {
    flags: BTreeMap<String, String>,
    aliases: BTreeSet<String>,
}

fn parse_help(help: &str) -> Help {
    let mut flags: BTreeMap<String, String> = BTreeMap::new();
    let mut aliases = BTreeSet::new();
    let mut current: Option<String> = None;
    for line in help.lines() {
        let t = line.trim_start();
        let indent = line.len() - t.len();
        if indent <= 6 && t.starts_with('-') {
            current = flags_in(t).into_iter().next();
        } else if indent <= 6 {
            current = None;
        }
        if let Some(f) = &current {
            let d = flags.entry(f.clone()).or_default();
            d.push_str(line);
            d.push('\n');
        }
        if let Some(i) = line.find("[alias") {
            let rest = &line[i..];
            aliases.extend(flags_in(&rest[..rest.find(']').unwrap_or(rest.len())]));
        }
    }
    Help { flags, aliases }
}

/// The subcommands the top-level help lists (`help` left out).
fn subcommands() -> Vec<String> {
    let top = help_of(&["--help"]);
    let list = top
        .split("Commands:\n")
        .nth(1)
        .expect("the top-level help lists its commands");
    let subs: Vec<String> = list
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|s| *s != "help")
        .map(str::to_string)
        .collect();
    assert!(subs.len() >= 7, "commands found: {subs:?}");
    subs
}

/// The section of a markdown text under the heading `### TITLE`, up to the
/// next heading of level 2 or 3 (a `#` comment in a code block is not one).
fn section<'a>(md: &'a str, title: &str) -> Option<&'a str> {
    let head = format!("\n### {title}\n");
    let start = md.find(&head)? + head.len();
    let rest = &md[start..];
    let end = ["\n## ", "\n### "]
        .iter()
        .filter_map(|h| rest.find(h))
        .min()
        .map_or(rest.len(), |i| i + 1);
    Some(&rest[..end])
}

/// Flags of cargo (not of locspace-gpu) that the README's commands use. A
/// flag the README names is either the binary's or one of these.
const CARGO_FLAGS: &[&str] = &[
    "--release",
    "--ignored",
    "--test",
    "--tests",
    "--lib",
    "--doc",
    "--example",
];

/// The README's heading over the flags that every computing command takes.
const SHARED: &str = "Flags of every command that computes";

#[test]
fn design_states_the_saved_state_version_the_code_writes() {
    let src = read("src/optimize/sweep/state.rs");
    let code = number_after(&src, "const STATE_VERSION: u32 = ")
        .expect("src/optimize/sweep/state.rs defines STATE_VERSION");
    // The state.json bullet of DESIGN section 8.
    let design = read("docs/DESIGN.md");
    let bullet = design
        .split("\n- ")
        .find(|b| b.starts_with("`state.json`"))
        .expect("DESIGN.md has a `state.json` bullet");
    let doc = number_after(&flat(bullet), "Version ")
        .expect("DESIGN.md's state.json bullet says `Version N`");
    assert_eq!(
        doc, code,
        "docs/DESIGN.md says the saved state is version {doc}; STATE_VERSION is {code}"
    );
    // And a sweep writes that version into its state.json.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let o = bin()
        .args(["optimize", "--landmarks", "2", "--placement", "inside"])
        .args(["--budget", "12", "--population", "2", "--resolution", "16"])
        .args(["--search-resolution", "16", "--theta-step", "30"])
        .args(["--backend", "cpu", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{o:?}");
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("state.json")).unwrap()).unwrap();
    assert_eq!(
        state["version"].as_u64(),
        Some(code),
        "state.json's version"
    );
}

/// Every long flag of every subcommand's `--help` is in the README, in the
/// section of its command, or, when every command that computes takes it,
/// in the shared section; and every flag the README names is one of the
/// binary's (or cargo's: [`CARGO_FLAGS`]). Within a command's section, a
/// flag named is that command's. `--help` itself (and the top level's
/// `--version`) need no mention. The hidden testing aid `--stop-after` is
/// not in the help, so neither is it asked for here.
#[test]
fn readme_names_every_flag_of_the_help_and_no_other() {
    let readme = read("README.md");
    let subs = subcommands();
    let helps: BTreeMap<String, Help> = subs
        .iter()
        .map(|s| (s.clone(), parse_help(&help_of(&[s.as_str(), "--help"]))))
        .collect();
    let own = |h: &Help| -> BTreeSet<String> {
        h.flags.keys().filter(|f| *f != "--help").cloned().collect()
    };
    // Flags taken by every command that has any: the shared section's.
    let computing: Vec<BTreeSet<String>> =
        helps.values().map(own).filter(|f| !f.is_empty()).collect();
    assert!(
        computing.len() >= 6,
        "commands with flags: {}",
        computing.len()
    );
    let shared: BTreeSet<String> = computing
        .iter()
        .skip(1)
        .fold(computing[0].clone(), |a, b| &a & b);
    assert!(shared.contains("--backend"), "shared flags: {shared:?}");
    let shared_text = section(&readme, SHARED)
        .unwrap_or_else(|| panic!("README.md has no section `### {SHARED}`"));
    let in_shared: BTreeSet<String> = flags_in(shared_text).into_iter().collect();
    let mut missing = Vec::new();
    for f in &shared {
        if !in_shared.contains(f) {
            missing.push(format!("{f} (in `### {SHARED}`)"));
        }
    }
    let mut all = BTreeSet::new();
    for (sub, h) in &helps {
        all.extend(h.flags.keys().cloned());
        all.extend(h.aliases.iter().cloned());
        let text =
            section(&readme, sub).unwrap_or_else(|| panic!("README.md has no section `### {sub}`"));
        let named: BTreeSet<String> = flags_in(text).into_iter().collect();
        for f in own(h).difference(&shared) {
            if !named.contains(f) {
                missing.push(format!("{sub} {f} (in `### {sub}`)"));
            }
        }
        for f in &named {
            let ok = h.flags.contains_key(f)
                || h.aliases.contains(f)
                || CARGO_FLAGS.contains(&f.as_str());
            assert!(
                ok,
                "README's `### {sub}` names {f}, which `{sub}` does not take"
            );
        }
    }
    assert!(missing.is_empty(), "README.md lacks: {missing:?}");
    all.extend(parse_help(&help_of(&["--help"])).flags.into_keys());
    for f in CARGO_FLAGS {
        assert!(
            !all.contains(*f),
            "{f} is the binary's own: take it off CARGO_FLAGS"
        );
    }
    let unknown: BTreeSet<String> = flags_in(&readme)
        .into_iter()
        .filter(|f| !all.contains(f) && !CARGO_FLAGS.contains(&f.as_str()))
        .collect();
    assert!(
        unknown.is_empty(),
        "README.md names flags no command takes: {unknown:?}"
    );
}

/// The exit codes the binary returns, from its source (`Ok(N)`,
/// `exit(N)`, `const ..: i32 = N;` in src/cli and src/main.rs, and the
/// `=> N,` arms of `cli::exit_code`), each with the commands whose file
/// returns it (`main` for the shared ones).
fn exit_codes_in_source() -> BTreeMap<u64, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // A command in a folder of its own (src/cli/serve/) is named after it.
    let mut files: Vec<(PathBuf, Option<String>)> = Vec::new();
    for e in std::fs::read_dir(root.join("src/cli")).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            let name = p.file_name().unwrap().to_string_lossy().replace('_', "-");
            for f in std::fs::read_dir(&p).unwrap() {
                files.push((f.unwrap().path(), Some(name.clone())));
            }
        } else {
            files.push((p, None));
        }
    }
    files.push((root.join("src/main.rs"), None));
    let mut codes: BTreeMap<u64, BTreeSet<String>> = BTreeMap::new();
    for (f, folder) in files {
        let stem =
            folder.unwrap_or_else(|| f.file_stem().unwrap().to_string_lossy().replace('_', "-"));
        // signal.rs: the interrupt code of every command.
        let cmd = if matches!(stem.as_str(), "mod" | "term" | "signal") {
            "main".to_string()
        } else {
            stem
        };
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        for pat in ["Ok(", "exit(", ": i32 = ", "=> "] {
            for (i, _) in code.match_indices(pat) {
                let rest = &code[i + pat.len()..];
                let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
                let after = rest[digits.len()..].chars().next();
                let closes = matches!(after, Some(')' | ';' | ','));
                if !digits.is_empty() && closes && (pat != "=> " || cmd == "main") {
                    codes
                        .entry(digits.parse().unwrap())
                        .or_default()
                        .insert(cmd.clone());
                }
            }
        }
    }
    codes
}

/// The entries of an exit-code list: `Exit codes: 0 success; 2 bad input
/// ...; 1 any other failure.` (or the body of DESIGN section 9), each
/// entry's code and text, up to the first entry that does not start with a
/// number.
fn exit_code_list(text: &str) -> BTreeMap<u64, String> {
    text.split(';')
        .map_while(|e| {
            let e = e.trim();
            let n: String = e.chars().take_while(|c| c.is_ascii_digit()).collect();
            Some((n.parse().ok()?, e.to_string()))
        })
        .collect()
}

/// README's and DESIGN's exit-code lists name every exit code the binary
/// returns, and no other; a code that only some commands return (3, 4,
/// 130) is listed with every such command named in backticks
/// (`optimize --target X` for optimize's 4).
#[test]
fn exit_code_lists_name_every_code_and_its_commands() {
    let source = exit_codes_in_source();
    let found: BTreeSet<u64> = source.keys().copied().collect();
    assert_eq!(
        found,
        BTreeSet::from([0, 1, 2, 3, 4, 130]),
        "the exit codes in src/cli changed: update README.md, DESIGN section 9 and this list"
    );
    let readme = read("README.md");
    let readme_list = flat(
        readme
            .split("\nExit codes: ")
            .nth(1)
            .expect("README.md has an `Exit codes:` paragraph"),
    );
    let design = read("docs/DESIGN.md");
    let design_list = flat(
        design
            .split("## 9. Exit codes")
            .nth(1)
            .expect("DESIGN.md has section 9, Exit codes"),
    );
    // main.rs's module doc, the first thing a reader of the binary sees.
    let main_doc: String = read("src/main.rs")
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .collect::<Vec<_>>()
        .join(" ");
    let main_list = flat(
        main_doc
            .split("Exit codes: ")
            .nth(1)
            .expect("src/main.rs's doc has an `Exit codes:` list"),
    );
    for (doc, text) in [
        ("README.md", readme_list),
        ("docs/DESIGN.md", design_list),
        ("src/main.rs", main_list),
    ] {
        let list = exit_code_list(&text);
        let listed: BTreeSet<u64> = list.keys().copied().collect();
        assert_eq!(listed, found, "{doc}: the exit codes listed");
        for (code, cmds) in &source {
            if [0, 1, 2].contains(code) {
                continue;
            }
            // A code of every command (`main`) names none in particular.
            for cmd in cmds.iter().filter(|c| *c != "main") {
                assert!(
                    list[code].contains(&format!("`{cmd}")),
                    "{doc}: exit {code} does not name `{cmd}` (returned by src/cli/{cmd}): {:?}",
                    list[code]
                );
            }
        }
    }
}

/// The optional columns of a landmarks file are those that
/// src/scene/landmarks_csv.rs accepts, in the README, in DESIGN and in the
/// flag's help.
#[test]
fn landmarks_file_columns_are_the_ones_the_reader_accepts() {
    let src = read("src/scene/landmarks_csv.rs");
    let list = src
        .split("const OPTIONAL")
        .nth(1)
        .and_then(|r| r.split("];").next())
        .expect("landmarks_csv.rs defines OPTIONAL");
    let columns: Vec<&str> = list.split('"').skip(1).step_by(2).collect();
    assert!(
        columns.len() >= 5 && columns.contains(&"name"),
        "{columns:?}"
    );
    let readme = read("README.md");
    let bullet = section(&readme, SHARED)
        .and_then(|s| s.split("\n- ").find(|b| b.starts_with("`--landmarks-file")))
        .expect("README's shared flags have a `--landmarks-file` item");
    let design = read("docs/DESIGN.md");
    let paragraph = design
        .split("\n\n")
        .find(|p| p.starts_with("A landmarks file (`--landmarks-file"))
        .expect("DESIGN.md has the landmarks file paragraph");
    let help = parse_help(&help_of(&["build", "--help"]));
    let flag_help = &help.flags["--landmarks-file"];
    for c in &columns {
        let quoted = format!("`{c}`");
        assert!(
            bullet.contains(&quoted),
            "README's --landmarks-file lacks {quoted}"
        );
        assert!(
            paragraph.contains(&quoted),
            "DESIGN's landmarks file lacks {quoted}"
        );
        assert!(flag_help.contains(c), "--landmarks-file's help lacks {c}");
    }
    assert!(bullet.contains("`x,y`") && paragraph.contains("`x,y`"));
}

/// The files under `dir` (relative to the package root) whose names end
/// with `ext`, at every depth, as paths relative to the root.
fn files_under(dir: &str, ext: &str) -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    let mut stack = vec![root.join(dir)];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.to_string_lossy().ends_with(ext) {
                out.push(p.strip_prefix(root).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    out
}

/// The comment text of a Rust file: what follows `//` on lines that are
/// comments (`//`, `///`, `//!`), one per line.
fn comments(rust: &str) -> String {
    rust.lines()
        .filter_map(|l| l.trim_start().strip_prefix("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The repository paths a text names: a word that starts with one of the
/// repository's top-level folders and a slash (`src/map/pnm.rs`,
/// `scenes/maps/`), not inside a longer path or word. Placeholders in
/// capitals (`tests/all/NAME.rs`, `shaders/X.wgsl`) and patterns (`*`,
/// `{`) are no path.
fn repository_paths(text: &str, roots: &[String]) -> Vec<String> {
    let is_path = |c: char| c.is_ascii_alphanumeric() || "_./-".contains(c);
    let mut out = Vec::new();
    for (i, _) in text.char_indices() {
        let before = text[..i].chars().next_back();
        if before.is_some_and(|c| is_path(c) || c == ':') {
            continue;
        }
        let rest = &text[i..];
        if !roots.iter().any(|r| rest.starts_with(r.as_str())) {
            continue;
        }
        let word: String = rest.chars().take_while(|&c| is_path(c)).collect();
        let word = word.trim_end_matches(['.', ',', ':', ';']);
        let placeholder = word
            .split(['/', '.', '_', '-'])
            .any(|w| !w.is_empty() && w.chars().all(|c| c.is_ascii_uppercase()));
        let pattern = rest[word.len()..].starts_with(['*', '{', '<']);
        if !placeholder && !pattern {
            out.push(word.to_string());
        }
    }
    out
}

/// Every repository path that README.md, ARCHITECTURE.md, BENCHMARKS.md,
/// docs/*.md and the comments of src/ name exists (a file, or a folder
/// when it ends with `/`), so that a file moved or renamed takes its
/// mentions along.
#[test]
fn every_repository_path_named_in_docs_and_comments_exists() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut roots: Vec<String> = std::fs::read_dir(root)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.') && n != "target")
        .map(|n| format!("{n}/"))
        .collect();
    roots.sort();
    assert!(roots.contains(&"src/".to_string()), "{roots:?}");
    let mut texts: Vec<(String, String)> = ["README.md", "ARCHITECTURE.md", "BENCHMARKS.md"]
        .into_iter()
        .chain(files_under("docs", ".md").iter().map(String::as_str))
        .map(|f| (f.to_string(), read(f)))
        .collect();
    let sources = files_under("src", ".rs");
    assert!(sources.len() > 50, "{} files in src", sources.len());
    for f in sources {
        let c = comments(&read(&f));
        texts.push((f, c));
    }
    let mut missing = Vec::new();
    let mut named = 0;
    for (file, text) in &texts {
        for p in repository_paths(text, &roots) {
            named += 1;
            if !root.join(&p).exists() {
                missing.push(format!("{file}: {p}"));
            }
        }
    }
    assert!(named > 100, "only {named} paths found: the scan is broken");
    assert!(
        missing.is_empty(),
        "paths named that do not exist:\n{}",
        missing.join("\n")
    );
}

/// README.md and ARCHITECTURE.md, what a clone of the repository is read
/// by, link nowhere outside it: no URL, no path above the checkout, and
/// every markdown link's target is a file of the repository.
#[test]
fn readme_and_architecture_link_nowhere_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for doc in ["README.md", "ARCHITECTURE.md"] {
        let text = read(doc);
        assert!(
            !text.contains("../"),
            "{doc} names a path above the checkout"
        );
        // A URL only of this machine (the address `serve` prints).
        for (i, _) in text.match_indices("://") {
            let host = &text[i + 3..];
            assert!(
                ["127.0.0.1", "localhost", "[::1]"]
                    .iter()
                    .any(|h| host.starts_with(h)),
                "{doc} links out: {}",
                &text[i.saturating_sub(8)..(i + 40).min(text.len())]
            );
        }
        for (i, _) in text.match_indices("](") {
            let target: String = text[i + 2..].chars().take_while(|&c| c != ')').collect();
            let file = target.split('#').next().unwrap();
            assert!(
                file.is_empty() || root.join(file).exists(),
                "{doc} links to {target}, not a file of the repository"
            );
        }
    }
}

/// The comments of src/ say what is, not what was: no issue numbers (the
/// tracker is not in the repository; a test names the probe it keeps) and
/// no comparison with an earlier version ("of before", "It was").
#[test]
fn source_comments_speak_of_the_present() {
    let mut found = Vec::new();
    for f in files_under("src", ".rs") {
        for line in comments(&read(&f)).split('\n') {
            let lower = line.to_lowercase();
            let issue = lower
                .match_indices("issue ")
                .any(|(i, _)| lower[i + 6..].starts_with(|c: char| c.is_ascii_digit()));
            if issue || lower.contains("of before") || line.contains("It was ") {
                found.push(format!("{f}: {}", line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "history in comments:\n{}",
        found.join("\n")
    );
}
