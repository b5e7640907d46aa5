//! The scene file's schema as serde reads it (DESIGN.md section 6): names
//! and types of fields, each value a check may point at kept with where it
//! came from ([`Given`]).
//!
//! Owns the two reading passes and their messages: plain TOML first (so a
//! syntax error is reported as one), then the schema, with the field path
//! of a refusal from `serde_path_to_error` and its line from TOML's span.
//! It never judges a value: validate.rs does.

use crate::error::{Error, Result};
use serde::Deserialize;
use std::ops::Range;
use toml::Spanned;

/// Where a value came from: a span of the file, or an override (named as
/// [`super::SceneOverrides`] names it), so that a refusal names the input
/// the user gave.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum At {
    Span(Range<usize>),
    Override(&'static str),
}

/// A value and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Given<T> {
    pub value: T,
    pub at: At,
}

impl<T> Given<T> {
    /// A value given by an override instead of the file.
    pub fn overriding(name: &'static str, value: T) -> Given<T> {
        Given {
            value,
            at: At::Override(name),
        }
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Given<T> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = Spanned::<T>::deserialize(d)?;
        Ok(Given {
            at: At::Span(s.span()),
            value: s.into_inner(),
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawScene {
    pub name: Option<String>,
    pub workspace: RawWorkspace,
    pub sensor: Given<RawSensor>,
    /// The robot's sensors (`[[sensors]]`); empty: `[sensor]` is the one.
    #[serde(default)]
    pub sensors: Vec<Given<RawListedSensor>>,
    pub grid: RawGrid,
    pub robot: Option<RawRobot>,
    pub optimize: Option<RawOptimize>,
    pub markers: Option<RawMarkers>,
    #[serde(default)]
    pub landmarks: Vec<Given<RawLandmark>>,
    #[serde(default)]
    pub plan: Vec<Given<RawPlan>>,
    #[serde(default)]
    pub roi: Vec<Given<RawRoi>>,
}

/// A region of interest: a simple polygon, or a mask image in the map's
/// frame (a path relative to the scene file); roi.rs refuses both or
/// neither.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRoi {
    pub polygon: Option<RawRing>,
    pub mask: Option<Given<String>>,
    pub name: Option<String>,
}

/// A polygon: each vertex with its span. A vertex is read as a list (not a
/// `[f64; 2]`, which would silently drop a third number) and its length
/// checked.
pub(crate) type RawRing = Given<Vec<Given<Vec<f64>>>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWorkspace {
    /// Either the rings (`outer`, `holes`), a map (`map`, `unknown`,
    /// `region`) or a drawing (`dxf`, `dxf_*`, `region`); validate.rs
    /// refuses a mix.
    pub outer: Option<RawRing>,
    #[serde(default)]
    pub holes: Option<Given<Vec<RawRing>>>,
    /// A ROS map YAML file, relative to the scene file.
    pub map: Option<Given<String>>,
    pub unknown: Option<Given<String>>,
    pub region: Option<Given<Vec<f64>>>,
    /// Metres within which a map's outline is simplified (0: exact).
    pub simplify: Option<Given<f64>>,
    /// A CAD drawing (DXF), relative to the scene file, with its obstacle
    /// layers, unit and raster pixel (scene/drawing.rs).
    pub dxf: Option<Given<String>>,
    pub dxf_layers: Option<Given<Vec<String>>>,
    pub dxf_units: Option<Given<String>>,
    pub dxf_resolution: Option<Given<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSensor {
    /// A number or "inf"; read as any value so that a wrong type gets a
    /// message about the range, not about an untagged enum. Required
    /// unless the scene lists `[[sensors]]` (sensors.rs says which).
    pub range: Option<Given<toml::Value>>,
    pub fov_deg: Option<Given<f64>>,
    pub min_landmarks: Given<i64>,
}

/// One of `[[sensors]]` (scene/sensors.rs validates it).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawListedSensor {
    pub name: Option<Given<String>>,
    pub yaw_deg: Option<Given<f64>>,
    pub fov_deg: Given<f64>,
    /// A number or "inf", as `[sensor] range`.
    pub range: Given<toml::Value>,
    pub min_range: Option<Given<f64>>,
    /// Mounting position in the robot's frame (x along the heading, y to
    /// its left), scene units; default 0.
    pub x: Option<Given<f64>>,
    pub y: Option<Given<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGrid {
    pub resolution: Option<Given<i64>>,
    pub cell_size: Option<Given<f64>>,
    pub theta_step_deg: Given<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub radius: Given<f64>,
    #[serde(default)]
    pub pan_limit_deg: Option<Given<f64>>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawOptimize {
    pub placement: Option<Given<String>>,
    pub min_distance: Option<Given<f64>>,
    pub min_component: Option<Given<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawLandmark {
    pub x: Given<f64>,
    pub y: Given<f64>,
    pub name: Option<String>,
    pub normal_deg: Option<Given<f64>>,
    pub max_incidence_deg: Option<Given<f64>>,
    pub min_range: Option<Given<f64>>,
    pub range: Option<Given<f64>>,
}

/// `[markers]`: the scene-wide defaults of the landmarks' marker fields.
#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMarkers {
    pub max_incidence_deg: Option<Given<f64>>,
    pub min_range: Option<Given<f64>>,
    pub range: Option<Given<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPlan {
    pub start: Given<Vec<f64>>,
    pub goal: Given<Vec<f64>>,
    pub start_pan_deg: Option<Given<f64>>,
    pub goal_pan_deg: Option<Given<f64>>,
}

/// Resolves byte offsets to 1-based lines and columns. Works on bytes so
/// that an offset inside a multi-byte character cannot panic.
pub(crate) struct Lines<'a>(pub &'a str);

impl Lines<'_> {
    pub fn line(&self, offset: usize) -> usize {
        let b = self.0.as_bytes();
        b[..offset.min(b.len())]
            .iter()
            .filter(|&&c| c == b'\n')
            .count()
            + 1
    }

    pub fn column(&self, offset: usize) -> usize {
        let b = self.0.as_bytes();
        let head = &b[..offset.min(b.len())];
        let start = head.iter().rposition(|&c| c == b'\n').map_or(0, |p| p + 1);
        // Count characters, not bytes.
        head[start..]
            .iter()
            .filter(|&&c| (c & 0xC0) != 0x80)
            .count()
            + 1
    }

    /// The line of a value from the file; `None` for an override.
    pub fn of(&self, at: &At) -> Option<usize> {
        match at {
            At::Span(s) => Some(self.line(s.start)),
            At::Override(_) => None,
        }
    }
}

/// Reads `text` into the schema; `origin` names the file in messages.
pub(crate) fn read(text: &str, origin: &str) -> Result<RawScene> {
    let lines = Lines(text);
    // Pass 1: plain TOML, so that a syntax error is reported as one.
    if let Err(e) = text.parse::<toml::Table>() {
        let (line, col) = match e.span() {
            Some(s) => (Some(lines.line(s.start)), Some(lines.column(s.start))),
            None => (None, None),
        };
        return Err(Error::Parse {
            origin: origin.to_string(),
            line,
            message: format!(
                "not valid TOML{}: {}",
                col.map(|c| format!(" (column {c})")).unwrap_or_default(),
                e.message().trim()
            ),
        });
    }
    // Pass 2: the schema (names and types of fields).
    let schema_error = |e: toml::de::Error, field: String| {
        let message = plain_serde_message(e.message().trim());
        Error::Parse {
            origin: origin.to_string(),
            line: e.span().map(|s| lines.line(s.start)),
            message: if field.is_empty() {
                message
            } else {
                format!("`{field}`: {message}")
            },
        }
    };
    let de = toml::Deserializer::parse(text).map_err(|e| schema_error(e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = field_path(e.path());
        schema_error(e.into_inner(), field)
    })
}

/// The dotted path of a field in the file's terms (`landmarks[0].x`),
/// without the private keys through which `Spanned` reads its value.
fn field_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut out = String::new();
    for segment in path.iter() {
        match segment {
            Segment::Seq { index } => out.push_str(&format!("[{index}]")),
            Segment::Map { key } if key.starts_with("$__") => {}
            Segment::Map { key } | Segment::Enum { variant: key } => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(key);
            }
            Segment::Unknown => {}
        }
    }
    out
}

/// The deserialiser's words, in the scene file's terms.
fn plain_serde_message(m: &str) -> String {
    let mut s = m
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected a whole number")
        .replace("expected a sequence", "expected an array");
    // "expected struct RawSensor" -> "expected a table".
    while let Some(i) = s.find("struct Raw") {
        let end = s[i + 10..]
            .find(|c: char| !c.is_ascii_alphanumeric())
            .map_or(s.len(), |p| i + 10 + p);
        s.replace_range(i..end, "a table");
    }
    if s.starts_with("missing field") {
        s.push_str(" (it is required)");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refusal(text: &str) -> String {
        match read(text, "t.toml") {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    const OK: &str = "[workspace]\nouter = [[0, 0], [1, 0], [1, 1]]\n[sensor]\nrange = 1\nfov_deg = 90\nmin_landmarks = 1\n[grid]\nresolution = 4\ntheta_step_deg = 10\n";

    #[test]
    fn field_paths_name_the_field_not_spanned_internals() {
        assert!(read(OK, "t.toml").is_ok());
        let m = refusal(&OK.replace("fov_deg = 90", "fov = 90"));
        assert!(
            m.starts_with("t.toml:5: `sensor.fov`: unknown field"),
            "{m}"
        );
        let m = refusal(&(OK.to_string() + "[[landmarks]]\nx = 1\ny = 1\n[[landmarks]]\nz = 2\n"));
        assert!(m.starts_with("t.toml:14: `landmarks[1].z`"), "{m}");
        let m = refusal(&OK.replace("[1, 1]]", "[1, \"a\"]]"));
        assert!(m.contains("`workspace.outer[2][1]`"), "{m}");
        assert!(!m.contains("$__"), "{m}");
    }
}
