//! The size rules of the code, kept by a test rather than by habit: no
//! function of src/ over [`MAX_FN_LINES`] lines, no file of src/ over
//! [`MAX_FILE_LINES`] lines of code outside its tests (the lines before
//! its `#[cfg(test)]` module). A function is counted from its `fn` line to
//! its closing brace, braces in strings, characters and comments aside.
//! The files over the rule today are listed in [`KNOWN_LONG_FILES`].

use std::path::Path;

const MAX_FN_LINES: usize = 120;
const MAX_FILE_LINES: usize = 700;

/// Files over [`MAX_FILE_LINES`] today, each to be split; the list may only
/// shrink (a listed file within the rule fails too, so that it leaves).
const KNOWN_LONG_FILES: &[&str] = &[];

/// The .rs files of src/, at every depth, relative to the package root.
fn sources() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    let mut stack = vec![root.join("src")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p.strip_prefix(root).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    out.sort();
    out
}

/// The lines of a file before its test module, trailing blank lines off.
fn non_test_lines(text: &str) -> Vec<&str> {
    let mut lines: Vec<&str> = text
        .lines()
        .take_while(|l| !l.starts_with("#[cfg(test)]"))
        .collect();
    while lines.last().is_some_and(|l| l.trim().is_empty()) {
        lines.pop();
    }
    lines
}

/// The braces of each line, with string and character literals and `//`
/// comments removed; a string may span lines (`in_string` carries it).
fn braces(line: &str, in_string: &mut bool) -> String {
    let b: Vec<char> = line.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if *in_string {
            match c {
                '\\' => i += 1,
                '"' => *in_string = false,
                _ => {}
            }
        } else if c == '"' {
            *in_string = true;
        } else if c == '/' && b.get(i + 1) == Some(&'/') {
            break;
        } else if c == '\'' && b.get(i + 2) == Some(&'\'') {
            i += 2;
        } else if c == '\'' && b.get(i + 1) == Some(&'\\') {
            // '\n', '\'', '\u{..}': up to the closing quote.
            i += 2;
            while i < b.len() && b[i] != '\'' {
                i += 1;
            }
        } else if c == '{' || c == '}' {
            out.push(c);
        }
        i += 1;
    }
    out
}

/// The name of the function a line declares, if it declares one.
fn declared_fn(line: &str) -> Option<&str> {
    let mut words = line.split_whitespace().peekable();
    while let Some(w) = words.next() {
        let modifier = w.starts_with("pub") || ["const", "async", "unsafe"].contains(&w);
        if w == "fn" {
            let name = words.next()?;
            return Some(name.split(['(', '<']).next().unwrap_or(name));
        }
        if !modifier {
            return None;
        }
    }
    None
}

/// Each function of `lines` with its length in lines.
fn function_lengths<'a>(lines: &[&'a str]) -> Vec<(&'a str, usize, usize)> {
    let mut in_string = false;
    let kept: Vec<String> = lines.iter().map(|l| braces(l, &mut in_string)).collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(name) = declared_fn(line) else {
            continue;
        };
        let mut depth = 0i64;
        for (j, k) in kept.iter().enumerate().skip(i) {
            depth += k.matches('{').count() as i64 - k.matches('}').count() as i64;
            let opened = kept[i..=j].iter().any(|k| k.contains('{'));
            // A declaration without a body (a trait's) ends at its `;`.
            if !opened && lines[j].trim_end().ends_with(';') {
                break;
            }
            if opened && depth == 0 {
                out.push((name, i + 1, j - i + 1));
                break;
            }
        }
    }
    out
}

#[test]
fn the_brace_counter_measures_what_it_should() {
    let text = "fn a() {\n    let s = \"{\";\n    let c = '}';\n    // }\n}\nfn b();\npub(crate) fn c<T>(x: T) {\n}\n";
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(function_lengths(&lines), [("a", 1, 5), ("c", 7, 2)]);
}

#[test]
fn no_function_over_120_lines_and_no_file_over_700_lines_of_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files = sources();
    assert!(files.len() > 50, "{} files in src", files.len());
    let (mut long, mut functions) = (Vec::new(), 0);
    for f in &files {
        let text = std::fs::read_to_string(root.join(f)).unwrap();
        let lines = non_test_lines(&text);
        let known = KNOWN_LONG_FILES.contains(&f.as_str());
        if (lines.len() > MAX_FILE_LINES) != known {
            long.push(format!(
                "{f}: {} lines of code{}",
                lines.len(),
                if known {
                    ", listed in KNOWN_LONG_FILES: take it off"
                } else {
                    ""
                }
            ));
        }
        for (name, at, n) in function_lengths(&lines) {
            functions += 1;
            if n > MAX_FN_LINES {
                long.push(format!("{f}:{at}: fn {name}, {n} lines"));
            }
        }
    }
    assert!(functions > 500, "only {functions} functions found");
    assert!(
        long.is_empty(),
        "over the size rules ({MAX_FN_LINES} lines a function, {MAX_FILE_LINES} a file):\n{}",
        long.join("\n")
    );
}
