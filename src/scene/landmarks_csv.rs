//! Landmarks from a CSV file (`x,y[,name]` and optionally the marker
//! columns `normal_deg`, `max_incidence_deg`, `min_range`, `range`, one
//! landmark per line, scene or map frame, scene units), in place of a scene's own: how a user brings the
//! markers surveyed in a building to any command. The `markers.csv` that
//! `build` and `optimize` write is such a file (its columns in another
//! order, and the wall columns `wall_x0`, `wall_y0`, `wall_x1`, `wall_y1`,
//! which are read and ignored: the wall is found again from the position;
//! so is the optimiser's `status` column, `existing` or `new`).
//! Each position is checked
//! and snapped onto a wall exactly as a scene file's landmark is; a refusal
//! names the CSV file, its line and what is valid. Reads only; never touches
//! the grid.

use super::place::MarkerFields;
use super::{Landmark, MAX_LANDMARKS, Scene, place};
use crate::error::{Error, Result};
use crate::fmt::short;
use glam::DVec2;
use std::path::Path;

/// One row as the csv crate reads it.
#[derive(serde::Deserialize)]
struct Row {
    x: f64,
    y: f64,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    normal_deg: Option<f64>,
    #[serde(default)]
    max_incidence_deg: Option<f64>,
    #[serde(default)]
    min_range: Option<f64>,
    #[serde(default)]
    range: Option<f64>,
}

/// Columns a header may have besides `x` and `y`, each at most once.
const OPTIONAL: [&str; 5] = [
    "name",
    "normal_deg",
    "max_incidence_deg",
    "min_range",
    "range",
];

/// The wall columns of markers.csv, and the optimiser's `status`
/// (`existing` or `new`): allowed, and ignored.
const IGNORED: [&str; 5] = ["wall_x0", "wall_y0", "wall_x1", "wall_y1", "status"];

/// `x` and `y` and optional columns, in any order, none twice.
fn header_ok(names: &[&str]) -> bool {
    let known = |n: &&str| ["x", "y"].contains(n) || OPTIONAL.contains(n) || IGNORED.contains(n);
    names.contains(&"x")
        && names.contains(&"y")
        && names.iter().all(known)
        && (0..names.len()).all(|i| !names[i + 1..].contains(&names[i]))
}

impl Scene {
    /// The same scene with the landmarks of the CSV file at `path` (a header
    /// naming `x` and `y` and any of `name`, `normal_deg`, `max_incidence_deg`,
    /// `min_range`, `range`, in any order, and markers.csv's wall columns,
    /// which are ignored; an empty field is not given, and takes the
    /// scene's `[markers]` default; a UTF-8 byte-order mark and CRLF line
    /// ends are fine). Landmark b is the file's b-th data line.
    pub fn with_landmarks_file(&self, path: &Path) -> Result<Scene> {
        let text = crate::text::read_utf8(
            path,
            "cannot read the landmarks file",
            "a landmarks file is CSV text",
        )?;
        self.with_landmarks_csv(&text, &path.display().to_string())
    }

    /// [`Scene::with_landmarks_file`] on text; `origin` names it in messages.
    pub fn with_landmarks_csv(&self, text: &str, origin: &str) -> Result<Scene> {
        let invalid = |line: Option<usize>, field: &str, message: String| Error::Invalid {
            origin: origin.to_string(),
            field: field.to_string(),
            line,
            message,
        };
        let text = text.trim_start_matches('\u{feff}');
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header = reader
            .headers()
            .map_err(|e| invalid(Some(1), "header", format!("not CSV: {e}")))?
            .clone();
        let names: Vec<&str> = header.iter().collect();
        if !header_ok(&names) {
            return Err(invalid(
                Some(1),
                "header",
                format!(
                    "{:?}: the first line must name the columns `x` and `y` and any of `{}` (in any order, each at most once; markers.csv's `{}` are read and ignored)",
                    names.join(","),
                    OPTIONAL.join("`, `"),
                    IGNORED.join("`, `")
                ),
            ));
        }
        let mut landmarks = Vec::new();
        let mut lines = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map(|p| p.line() as usize);
                invalid(line, "row", format!("not a CSV row: {e}"))
            })?;
            let line = record.position().map(|p| p.line() as usize);
            let row: Row = record.deserialize(Some(&header)).map_err(|e| {
                invalid(
                    line,
                    "x,y",
                    format!("{e}; give two numbers (scene units) and an optional name"),
                )
            })?;
            let p = DVec2::new(row.x, row.y);
            if !p.is_finite() {
                return Err(invalid(
                    line,
                    "x,y",
                    format!("({}, {}) is not a finite position", short(p.x), short(p.y)),
                ));
            }
            let pos = place::place_landmark(&self.workspace, p)
                .map_err(|m| invalid(line, "x,y", self.landmark_refusal(p, m)))?;
            let f = MarkerFields {
                normal_deg: row.normal_deg,
                max_incidence_deg: row.max_incidence_deg,
                min_range: row.min_range,
                range: row.range,
            };
            let name = row.name.filter(|n| !n.is_empty());
            let marker = place::marker(
                &self.workspace,
                &self.markers,
                self.sensors.range(),
                pos,
                &f,
            )
            .map_err(|(field, m)| {
                let who = name
                    .as_ref()
                    .map(|n| format!("landmark \"{n}\": "))
                    .unwrap_or_default();
                invalid(line, field, format!("{who}{m}"))
            })?;
            landmarks.push(Landmark { pos, name, marker });
            lines.push(line);
            if landmarks.len() > MAX_LANDMARKS {
                return Err(invalid(
                    line,
                    "row",
                    format!("more than {MAX_LANDMARKS} landmarks, the most a scene holds"),
                ));
            }
        }
        let pos: Vec<DVec2> = landmarks.iter().map(|l| l.pos).collect();
        let tol = place::same_marker_tolerance(&self.workspace);
        if let Some((a, b)) = place::twin(&pos, tol) {
            let named = |k: usize| {
                let name = landmarks[k].name.as_ref();
                let line = lines[k].map_or("a line".to_string(), |n| format!("line {n}"));
                (name.map(|n| format!("landmark \"{n}\"")), line)
            };
            let (name_b, _) = named(b);
            let (name_a, line_a) = named(a);
            let earlier = match name_a {
                Some(n) => format!("{n} ({line_a})"),
                None => format!("the landmark on {line_a}"),
            };
            let later = name_b.unwrap_or_else(|| "this landmark".into());
            let l = self.sensors.min_landmarks;
            let m = place::twin_message(&later, &earlier, pos[a], tol, l);
            return Err(invalid(lines[b], "x,y", m));
        }
        let mut s = self.clone();
        s.landmarks = landmarks;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneOverrides;

    fn scene() -> Scene {
        Scene::default_scene(&SceneOverrides::default()).unwrap()
    }

    #[test]
    fn reads_names_bom_and_crlf() {
        let s = scene()
            .with_landmarks_csv("\u{feff}x,y,name\r\n5,0,door\r\n0,2,\r\n", "m.csv")
            .unwrap();
        assert_eq!(s.landmarks.len(), 2);
        assert_eq!(s.landmarks[0].name.as_deref(), Some("door"));
        assert_eq!(s.landmarks[1].name, None);
        assert_eq!(s.landmarks[1].pos, DVec2::new(0.0, 2.0));
    }

    #[test]
    fn refusals_name_the_file_and_line() {
        let cases = [
            ("a,b\n1,2\n", "header", 1),
            ("x,y\n1,2\n5,oops\n", "x,y", 3),
            ("x,y\n1,2\nNaN,1\n", "x,y", 3),
            ("x,y\n5,5\n", "x,y", 2),
            ("x,y\n1,2\n50,50\n", "x,y", 3),
        ];
        for (text, field, line) in cases {
            match scene().with_landmarks_csv(text, "m.csv") {
                Err(Error::Invalid {
                    origin,
                    field: f,
                    line: l,
                    message,
                }) => {
                    assert_eq!(origin, "m.csv");
                    assert_eq!(f, field, "{text:?}: {message}");
                    assert_eq!(l, Some(line), "{text:?}: {message}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
    }
}
