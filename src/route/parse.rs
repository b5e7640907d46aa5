//! Route files: CSV text -> validated [`Route`]. Owns every refusal of a
//! route file (the file, the line, the column, what is valid); never
//! samples or judges poses.
//!
//! The format: a header `x,y,theta_deg`, then one pose per line (scene
//! units, degrees). A UTF-8 byte-order mark, CRLF line ends, spaces around
//! fields, empty lines and lines starting with `#` are accepted.

use super::{Route, RoutePose};
use crate::error::{Error, Result};
use crate::fmt::short;
use crate::geometry::Workspace;
use crate::pose::segment_in_w;
use glam::DVec2;

/// The columns of a route file, in order.
pub const COLUMNS: [&str; 3] = ["x", "y", "theta_deg"];

/// A refusal of `origin` at `line`.
fn invalid(origin: &str, field: impl Into<String>, line: u64, message: String) -> Error {
    Error::Invalid {
        origin: origin.to_string(),
        field: field.into(),
        line: Some(line as usize),
        message,
    }
}

/// The 1-based line of the record csv places at `byte`: csv's position
/// is where the previous record ended, before the line ends, empty lines
/// and comments it skipped (and its line count leaves empty lines out).
fn line_at(text: &str, byte: u64) -> u64 {
    let b = text.as_bytes();
    let mut i = (byte as usize).min(b.len());
    loop {
        while i < b.len() && (b[i] == b'\r' || b[i] == b'\n') {
            i += 1;
        }
        let line_start = i == 0 || b[i - 1] == b'\n' || b[i - 1] == b'\r';
        if i < b.len() && b[i] == b'#' && line_start {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else {
            break;
        }
    }
    1 + b[..i].iter().filter(|&&c| c == b'\n').count() as u64
}

/// Parses and validates a route against the workspace. `origin` names the
/// file in messages.
pub fn parse_route(bytes: &[u8], origin: &str, ws: &Workspace) -> Result<Route> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        Error::Parse {
            origin: origin.to_string(),
            line: Some(line),
            message: "not UTF-8 text; a route is a CSV file with the header x,y,theta_deg".into(),
        }
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let mut poses = Vec::new();
    let mut header_seen = false;
    for rec in reader.records() {
        let rec = rec.map_err(|e| Error::Parse {
            origin: origin.to_string(),
            line: e.position().map(|p| line_at(text, p.byte()) as usize),
            message: format!("not CSV: {e}"),
        })?;
        // csv's own line count skips empty lines; count the text's.
        let line = rec.position().map_or(0, |p| line_at(text, p.byte()));
        if !header_seen {
            let got: Vec<&str> = rec.iter().collect();
            if got != COLUMNS {
                return Err(invalid(
                    origin,
                    "header",
                    line,
                    format!(
                        "the first line must be the header `x,y,theta_deg`; found `{}`",
                        got.join(",")
                    ),
                ));
            }
            header_seen = true;
            continue;
        }
        poses.push(pose_of(&rec, origin, line, ws)?);
    }
    if !header_seen {
        return Err(invalid(
            origin,
            "header",
            1,
            "the file is empty; a route is the header `x,y,theta_deg` and one pose per line".into(),
        ));
    }
    if poses.is_empty() {
        return Err(invalid(
            origin,
            "x,y,theta_deg",
            2,
            "the route has no pose; give one pose per line after the header, e.g. `1.5,2,90`"
                .into(),
        ));
    }
    check_segments(&poses, origin, ws)?;
    Ok(Route {
        origin: origin.to_string(),
        poses,
    })
}

/// One pose line: three finite numbers, a position in W.
fn pose_of(rec: &csv::StringRecord, origin: &str, line: u64, ws: &Workspace) -> Result<RoutePose> {
    if rec.len() != COLUMNS.len() {
        return Err(invalid(
            origin,
            format!("line {line}"),
            line,
            format!(
                "{} field{} (`{}`); give three numbers x,y,theta_deg, e.g. `1.5,2,90`",
                rec.len(),
                if rec.len() == 1 { "" } else { "s" },
                rec.iter().collect::<Vec<_>>().join(",")
            ),
        ));
    }
    let mut v = [0.0; 3];
    for (k, name) in COLUMNS.iter().enumerate() {
        let s = &rec[k];
        v[k] = match s.parse::<f64>() {
            Ok(x) if x.is_finite() => x,
            Ok(_) => {
                return Err(invalid(
                    origin,
                    *name,
                    line,
                    format!("`{s}` is not a finite number; give a finite number"),
                ));
            }
            Err(_) => {
                return Err(invalid(
                    origin,
                    *name,
                    line,
                    format!("`{s}` is not a number; give a finite number"),
                ));
            }
        };
    }
    let pos = DVec2::new(v[0], v[1]);
    if let Some(m) = outside(ws, pos) {
        return Err(invalid(origin, "x,y", line, m));
    }
    Ok(RoutePose {
        pos,
        theta_deg: crate::geometry::heading_deg(v[2]),
        line: line as usize,
    })
}

/// Why `p` is not in the closed workspace, or `None`.
fn outside(ws: &Workspace, p: DVec2) -> Option<String> {
    if ws.contains(p) {
        return None;
    }
    let (lo, hi) = ws.bbox();
    let at = format!("({}, {})", short(p.x), short(p.y));
    let what = format!("the pose {at} is {}", ws.blocked_name(p));
    Some(format!(
        "{what}; give a position in the workspace (its bounding box is x in [{}, {}], y in [{}, {}]), walls included",
        short(lo.x),
        short(hi.x),
        short(lo.y),
        short(hi.y)
    ))
}

/// Every straight stretch between consecutive poses stays in W.
fn check_segments(poses: &[RoutePose], origin: &str, ws: &Workspace) -> Result<()> {
    for ab in poses.windows(2) {
        let (a, b) = (&ab[0], &ab[1]);
        if !segment_in_w(ws, a.pos, b.pos) {
            return Err(invalid(
                origin,
                "x,y",
                b.line as u64,
                format!(
                    "the straight drive from ({}, {}) (line {}) to ({}, {}) leaves the workspace (it crosses a wall or an obstacle); add poses that go around it",
                    short(a.pos.x),
                    short(a.pos.y),
                    a.line,
                    short(b.pos.x),
                    short(b.pos.y)
                ),
            ));
        }
    }
    Ok(())
}
