//! What every section's check shares: where a message points ([`Ctx`]:
//! the file's name and its lines, or the override that gave a value) and
//! how values are shown in messages. The sections' checks (validate,
//! place, polygon, roi, sensors) import this; it imports none of them.

use super::overrides;
use super::raw::{At, Given, Lines};
use crate::error::{Error, Result};
use crate::fmt::short;
use glam::DVec2;

/// Where messages point: the file's name and its lines.
pub(super) struct Ctx<'a> {
    pub origin: &'a str,
    pub lines: Lines<'a>,
}

impl Ctx<'_> {
    /// A refusal of a field of the file.
    pub fn invalid(
        &self,
        field: impl Into<String>,
        line: Option<usize>,
        message: impl Into<String>,
    ) -> Error {
        Error::Invalid {
            origin: self.origin.to_string(),
            field: field.into(),
            line,
            message: message.into(),
        }
    }

    /// A refusal of `field`'s value, which the file or an override gave;
    /// `value` is the value as shown to the user.
    pub fn refuse<T>(&self, field: &str, g: &Given<T>, value: String, message: String) -> Error {
        match g.at {
            At::Span(_) => self.invalid(field, self.lines.of(&g.at), message),
            At::Override(name) => overrides::refusal(name, field, self.origin, value, message),
        }
    }
}

/// A vertex for messages.
pub(super) fn pt(p: DVec2) -> String {
    format!("[{}, {}]", short(p.x), short(p.y))
}

/// A list of numbers for messages.
pub(super) fn list(v: &[f64]) -> String {
    let v: Vec<String> = v.iter().map(|&c| short(c)).collect();
    format!("[{}]", v.join(", "))
}

/// A range > 0, or `None` for "inf" (a string in any case, or TOML's inf);
/// `field` names it in a refusal.
pub(super) fn range(cx: &Ctx, g: &Given<toml::Value>, field: &str) -> Result<Option<f64>> {
    use toml::Value::{Float, Integer, String};
    let shown = match &g.value {
        Float(r) if r.is_finite() && *r > 0.0 => return Ok(Some(*r)),
        Float(r) if r.is_infinite() && *r > 0.0 => return Ok(None),
        Integer(r) if *r > 0 => return Ok(Some(*r as f64)),
        String(t) if t.trim().eq_ignore_ascii_case("inf") => return Ok(None),
        Float(r) => short(*r),
        Integer(r) => r.to_string(),
        String(t) => format!("\"{t}\""),
        other => format!("a {}", other.type_str()),
    };
    let m = format!(
        "{shown} is not a valid range; give a number > 0, or \"inf\" for an unlimited range"
    );
    Err(cx.refuse(field, g, shown, m))
}

/// `workspace.region` of a map or a drawing: a finite point `[x, y]` in
/// `frame` (metres), `None` when absent.
pub(super) fn region(
    cx: &Ctx,
    raw: &super::raw::RawWorkspace,
    frame: &str,
) -> Result<Option<DVec2>> {
    let Some(r) = &raw.region else {
        return Ok(None);
    };
    let v = &r.value;
    if v.len() != 2 || !v.iter().all(|c| c.is_finite()) {
        return Err(cx.invalid(
            "workspace.region",
            cx.lines.of(&r.at),
            format!(
                "{} is not a point; give [x, y] in {frame} (metres)",
                list(v)
            ),
        ));
    }
    Ok(Some(DVec2::new(v[0], v[1])))
}
