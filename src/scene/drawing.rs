//! `[workspace] dxf = "plan.dxf"`: the scene's fields of a CAD drawing
//! (`dxf_layers`, `dxf_units`, `dxf_resolution`, with `region` and
//! `simplify` as for maps) judged and handed to [`crate::map::dxf`]; a
//! refusal of the drawing names the scene's field and, in its message, the
//! DXF file and the entity or layer.
//!
//! Never reads the drawing itself (map/dxf/ does).

use super::field::Ctx;
use super::raw::{At, Given, RawWorkspace};
use crate::error::{Error, Result};
use crate::fmt::short;
use crate::geometry::Workspace;
use crate::map::MapWorld;
use crate::map::dxf::{DxfOptions, DxfUnits};
use glam::DVec2;
use std::path::Path;

/// Refuses a `dxf_*` field in a scene without `dxf`.
pub(super) fn refuse_stray(cx: &Ctx, raw: &RawWorkspace) -> Result<()> {
    if raw.dxf.is_some() {
        return Ok(());
    }
    let stray = [
        raw.dxf_layers.as_ref().map(|g| ("dxf_layers", &g.at)),
        raw.dxf_units.as_ref().map(|g| ("dxf_units", &g.at)),
        raw.dxf_resolution
            .as_ref()
            .map(|g| ("dxf_resolution", &g.at)),
    ];
    match stray.into_iter().flatten().next() {
        Some((name, at)) => Err(cx.invalid(
            format!("workspace.{name}"),
            cx.lines.of(at),
            "applies only to a drawing; give dxf = \"plan.dxf\" (a DXF file, relative to this file), or remove it",
        )),
        None => Ok(()),
    }
}

/// The workspace of `[workspace] dxf = ...`, simplified within `tol`
/// keeping `keep` in W, and the map it was outlined from.
pub(super) fn workspace(
    cx: &Ctx,
    raw: &RawWorkspace,
    dxf: &Given<String>,
    tol: f64,
    keep: &[DVec2],
) -> Result<(Workspace, Option<MapWorld>)> {
    let mixed = [
        raw.outer.as_ref().map(|g| ("outer", &g.at)),
        raw.holes.as_ref().map(|g| ("holes", &g.at)),
        raw.map.as_ref().map(|g| ("map", &g.at)),
        raw.unknown.as_ref().map(|g| ("unknown", &g.at)),
    ];
    if let Some((name, at)) = mixed.into_iter().flatten().next() {
        return Err(cx.invalid(
            format!("workspace.{name}"),
            cx.lines.of(at),
            format!(
                "both dxf and {name} are given; a drawing's obstacles are its entities on dxf_layers: give either dxf or {}",
                if name == "unknown" {
                    "a map with unknown".to_string()
                } else {
                    name.to_string()
                }
            ),
        ));
    }
    let options = options(cx, raw)?;
    let folder = Path::new(cx.origin).parent().unwrap_or(Path::new(""));
    let path = folder.join(&dxf.value);
    let mut world = crate::map::dxf::load(&path, &options).map_err(|e| {
        let field = match &e {
            Error::Invalid { field, .. } => field.as_str(),
            _ => "",
        };
        let given = |g: Option<&At>, name: &'static str| g.map(|at| (name, at.clone()));
        let (name, at) = match field {
            "dxf_layers" => given(raw.dxf_layers.as_ref().map(|g| &g.at), "dxf_layers"),
            "region" => given(raw.region.as_ref().map(|g| &g.at), "region"),
            "dxf_units" | "$INSUNITS" => given(raw.dxf_units.as_ref().map(|g| &g.at), "dxf_units"),
            "dxf_resolution" => given(raw.dxf_resolution.as_ref().map(|g| &g.at), "dxf_resolution"),
            _ => None,
        }
        .unwrap_or(("dxf", dxf.at.clone()));
        let message = match &e {
            Error::Io { source, .. } => format!("{e}: {source}"),
            _ => e.to_string(),
        };
        cx.invalid(format!("workspace.{name}"), cx.lines.of(&at), message)
    })?;
    world.simplify(tol, keep);
    Ok((world.workspace.clone(), Some(world)))
}

/// The drawing's options from the scene's fields, each checked.
fn options(cx: &Ctx, raw: &RawWorkspace) -> Result<DxfOptions> {
    let mut o = DxfOptions::default();
    if let Some(g) = &raw.dxf_layers {
        if g.value.is_empty() || g.value.iter().any(|l| l.trim().is_empty()) {
            return Err(cx.invalid(
                "workspace.dxf_layers",
                cx.lines.of(&g.at),
                "give the names of the layers whose entities are obstacles, such as [\"WALLS\", \"RACKS\", \"COLUMNS\"] (leave dxf_layers out to read every layer)",
            ));
        }
        o.layers = Some(g.value.clone());
    }
    if let Some(g) = &raw.dxf_units {
        o.units = Some(g.value.parse::<DxfUnits>().map_err(|_| {
            let names: Vec<String> = DxfUnits::names()
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect();
            cx.invalid(
                "workspace.dxf_units",
                cx.lines.of(&g.at),
                format!(
                    "\"{}\" is not a unit; give one of {} (the unit the drawing is drawn in; without it the drawing's $INSUNITS)",
                    g.value,
                    names.join(", ")
                ),
            )
        })?);
    }
    if let Some(g) = &raw.dxf_resolution {
        let v = g.value;
        if !(v.is_finite() && crate::map::yaml::RESOLUTION.contains(&v)) {
            return Err(cx.invalid(
                "workspace.dxf_resolution",
                cx.lines.of(&g.at),
                format!(
                    "{} is not valid; give metres per pixel of the drawing's raster in [0.0001, 1000], such as 0.05 (the default)",
                    short(v)
                ),
            ));
        }
        o.resolution = v;
    }
    o.region = super::field::region(cx, raw, "the drawing's frame")?;
    Ok(o)
}
