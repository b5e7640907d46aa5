//! The drawing file before the `dxf` crate reads it: ASCII or binary DXF,
//! whole (ending with the end-of-file group), and a DXF at all; each
//! refusal names the file and says what would be valid.
//!
//! An ASCII DXF is a sequence of group code / value line pairs, starting
//! with `0` / `SECTION` (after any `999` comments) and ending with `0` /
//! `EOF`; a binary DXF starts with the 22-byte sentinel
//! "AutoCAD Binary DXF\r\n\x1a\0" and ends with the group 0 and the string
//! "EOF" (Autodesk, DXF Reference: "DXF Files > ASCII DXF Files", "Binary
//! DXF Files"). The `dxf` crate reads both, so a binary DXF is read, not
//! refused.

use crate::error::{Error, Result};
use std::path::Path;

/// How the file is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Encoding {
    Ascii,
    Binary,
}

impl Encoding {
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Ascii => "ascii",
            Encoding::Binary => "binary",
        }
    }
}

const BINARY_SENTINEL: &[u8] = b"AutoCAD Binary DXF\r\n\x1a\0";

/// Reads and checks the file, then the drawing.
pub(super) fn read(path: &Path) -> Result<(dxf::Drawing, Encoding)> {
    let bytes = std::fs::read(path).map_err(Error::io(path, "cannot read the drawing"))?;
    let origin = path.display().to_string();
    let parse = |line: Option<usize>, message: String| Error::Parse {
        origin: origin.clone(),
        line,
        message,
    };
    let encoding = check(&bytes).map_err(|(line, m)| parse(line, m))?;
    // Text after R2007 is UTF-8, before it the code page's; the crate's
    // default is Windows-1252. A file that is valid UTF-8 is read as such.
    let text_encoding = if std::str::from_utf8(&bytes).is_ok() {
        encoding_rs::UTF_8
    } else {
        encoding_rs::WINDOWS_1252
    };
    // The crate is not known to panic on any input; should it, the panic
    // is a refusal of this file, not the end of the process.
    let loaded = std::panic::catch_unwind(|| {
        dxf::Drawing::load_with_encoding(&mut bytes.as_slice(), text_encoding)
    });
    match loaded {
        Ok(Ok(d)) => Ok((d, encoding)),
        Ok(Err(e)) => Err(parse(
            None,
            format!(
                "not a DXF drawing that can be read: {e}{}",
                if encoding == Encoding::Ascii {
                    " (line numbers count the file's lines)"
                } else {
                    " (offsets count the file's bytes)"
                }
            ),
        )),
        Err(_) => Err(parse(
            None,
            "the DXF reader failed on this file: open it in a CAD program and save it again as DXF (ASCII)".into(),
        )),
    }
}

/// The file's encoding when it looks like a whole DXF, else the line
/// (where there is one) and what is wrong.
fn check(bytes: &[u8]) -> std::result::Result<Encoding, (Option<usize>, String)> {
    if bytes.starts_with(b"AutoCAD Binary DXF") {
        if !bytes.starts_with(BINARY_SENTINEL) {
            return Err((None, "a binary DXF whose sentinel is damaged (it must begin with \"AutoCAD Binary DXF\", CR LF, SUB, NUL): save it again as DXF (ASCII)".into()));
        }
        // The last group: code 0 (one byte before R13, two after) then
        // "EOF" and its terminating NUL.
        if !bytes.ends_with(b"EOF\0") {
            return Err((
                None,
                format!(
                    "the binary DXF is truncated: its {} bytes do not end with the end-of-file group (0 / EOF); copy the whole file again or save it again",
                    bytes.len()
                ),
            ));
        }
        return Ok(Encoding::Binary);
    }
    if bytes.starts_with(b"AutoCAD DXB") {
        return Err((
            None,
            "a DXB (drawing interchange binary) file, not a DXF: save the drawing as DXF (ASCII)"
                .into(),
        ));
    }
    if bytes.len() >= 6 && bytes.starts_with(b"AC10") && bytes[4..6].iter().all(u8::is_ascii_digit)
    {
        return Err((None, "a DWG file, not a DXF: save the drawing as DXF (ASCII, or binary DXF) in the CAD program".into()));
    }
    let text = String::from_utf8_lossy(bytes);
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .collect();
    let mut pairs = lines.chunks(2).filter(|p| p.len() == 2);
    let first = pairs.find(|p| p[0].1 != "999");
    let starts_right = first.is_some_and(|p| p[0].1 == "0" && p[1].1 == "SECTION");
    if !starts_right {
        let shown: String = lines.first().map_or("", |l| l.1).chars().take(40).collect();
        return Err((
            Some(1),
            format!(
                "not a DXF file: an ASCII DXF is group code / value line pairs that begin with 0 / SECTION, but its first line is {shown:?}; give a drawing saved as DXF"
            ),
        ));
    }
    let filled: Vec<&(usize, &str)> = lines.iter().filter(|l| !l.1.is_empty()).collect();
    let ends_right = filled.len() >= 2
        && filled[filled.len() - 2].1 == "0"
        && filled[filled.len() - 1].1 == "EOF";
    if !ends_right {
        let last = filled.last().map_or(0, |l| l.0);
        let section = open_section(&lines);
        return Err((
            Some(last),
            format!(
                "the drawing is truncated: it ends at line {last}{} without the end-of-file group (0 / EOF); copy the whole file again or save it again",
                section
                    .map(|s| format!(", inside the {s} section"))
                    .unwrap_or_default()
            ),
        ));
    }
    Ok(Encoding::Ascii)
}

/// The section the file's last `0 / SECTION` opened, if no `0 / ENDSEC`
/// closed it.
fn open_section(lines: &[(usize, &str)]) -> Option<String> {
    let mut open = None;
    let mut k = 0;
    while k + 1 < lines.len() {
        match (lines[k].1, lines[k + 1].1) {
            ("0", "SECTION") => {
                open = lines.get(k + 3).map(|l| l.1.to_string());
            }
            ("0", "ENDSEC") => open = None,
            _ => {}
        }
        k += 2;
    }
    open
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHOLE: &str =
        "999\nwritten by hand\n  0\nSECTION\n  2\nENTITIES\n  0\nENDSEC\n  0\nEOF\n";

    #[test]
    fn a_whole_ascii_file_passes_and_a_cut_one_is_truncated() {
        assert_eq!(check(WHOLE.as_bytes()), Ok(Encoding::Ascii));
        let cut = &WHOLE[..WHOLE.find("ENDSEC").unwrap()];
        let (line, m) = check(cut.as_bytes()).unwrap_err();
        assert_eq!(line, Some(7));
        assert!(
            m.contains("truncated") && m.contains("ENTITIES section"),
            "{m}"
        );
    }

    #[test]
    fn other_files_are_named_for_what_they_are() {
        let (_, m) = check(b"\x89PNG\r\n\x1a\n....").unwrap_err();
        assert!(m.contains("not a DXF file"), "{m}");
        let (_, m) = check(b"AC1032\0\0\0\0").unwrap_err();
        assert!(m.contains("DWG"), "{m}");
        let mut bin = BINARY_SENTINEL.to_vec();
        bin.extend_from_slice(b"\0\0SECTION\0");
        let (_, m) = check(&bin).unwrap_err();
        assert!(m.contains("binary DXF is truncated"), "{m}");
        bin.extend_from_slice(b"\0\0EOF\0");
        assert_eq!(check(&bin), Ok(Encoding::Binary));
    }
}
