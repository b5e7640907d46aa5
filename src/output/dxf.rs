//! markers.dxf (`--markers-format dxf`): the markers back into the user's
//! CAD drawing, in the drawing's units and coordinates, so that an
//! installer overlays it on the building plan (DESIGN.md section 8,
//! "Marker lists").
//!
//! Layer `LOCSPACE_MARKERS`: per landmark a CIRCLE at its position (radius
//! [`MARKER_RADIUS`]), its label as TEXT beside it and, when it faces a
//! direction, a LINE of [`FACING_LENGTH`] from it along that direction.
//! Layer `LOCSPACE_LOCALIZABLE`: the outline of the projected localizable
//! area (cells localizable in some orientation), each ring a closed
//! LWPOLYLINE. `$INSUNITS` is the drawing's unit (metres for a scene not
//! read from a drawing). Written as DXF R2000 (AC1015, the first version
//! with `$INSUNITS` and LWPOLYLINE) by the `dxf` crate.
//!
//! Owns the file's layers, entities and units; computes nothing of the
//! localization space (it reads the build's localizable voxels).

use crate::engine::Build;
use crate::error::{Error, Result};
use crate::map::dxf::DxfUnits;
use crate::scene::Scene;
use dxf::entities::{Circle, Entity, EntityType, Line, LwPolyline, Text};
use dxf::enums::{AcadVersion, Units};
use dxf::tables::Layer;
use dxf::{Color, Drawing, LwPolylineVertex, Point};
use glam::DVec2;

/// The layer of the markers.
pub const MARKERS_LAYER: &str = "LOCSPACE_MARKERS";
/// The layer of the localizable area's outline.
pub const AREA_LAYER: &str = "LOCSPACE_LOCALIZABLE";
/// Radius of a marker's circle, metres.
pub const MARKER_RADIUS: f64 = 0.05;
/// Length of the line along the direction a marker faces, metres.
pub const FACING_LENGTH: f64 = 0.5;
/// Height of a marker's label, metres.
pub const LABEL_HEIGHT: f64 = 0.2;

/// The unit markers.dxf is written in: the drawing's, else metres.
pub fn units_of(scene: &Scene) -> DxfUnits {
    scene
        .map
        .as_ref()
        .and_then(|m| m.drawing.as_ref())
        .map_or(DxfUnits::Metres, |d| d.units)
}

fn header_units(u: DxfUnits) -> Units {
    match u {
        DxfUnits::Millimetres => Units::Millimeters,
        DxfUnits::Centimetres => Units::Centimeters,
        DxfUnits::Decimetres => Units::Decimeters,
        DxfUnits::Metres => Units::Meters,
        DxfUnits::Inches => Units::Inches,
        DxfUnits::Feet => Units::Feet,
        DxfUnits::Yards => Units::Yards,
    }
}

fn on(layer: &str, specific: EntityType) -> Entity {
    let mut e = Entity::new(specific);
    e.common.layer = layer.to_string();
    e
}

/// markers.dxf of a scene's landmarks and the build's localizable area.
pub fn markers_dxf(scene: &Scene, build: &Build) -> Result<Vec<u8>> {
    let units = units_of(scene);
    let s = 1.0 / units.metres();
    let at = |p: DVec2| Point::new(p.x * s, p.y * s, 0.0);
    let mut d = Drawing::new();
    d.header.version = AcadVersion::R2000;
    d.header.default_drawing_units = header_units(units);
    for (name, colour) in [(MARKERS_LAYER, 1), (AREA_LAYER, 3)] {
        d.add_layer(Layer {
            name: name.to_string(),
            color: Color::from_index(colour),
            ..Default::default()
        });
    }
    for (b, l) in scene.landmarks.iter().enumerate() {
        let circle = Circle::new(at(l.pos), MARKER_RADIUS * s);
        d.add_entity(on(MARKERS_LAYER, EntityType::Circle(circle)));
        let text = Text {
            location: at(l.pos + DVec2::splat(MARKER_RADIUS * 2.0)),
            text_height: LABEL_HEIGHT * s,
            value: scene.landmark_label(b),
            ..Default::default()
        };
        d.add_entity(on(MARKERS_LAYER, EntityType::Text(text)));
        if let Some(n) = l.marker.normal {
            let tip = l.pos + DVec2::from_angle(n) * FACING_LENGTH;
            let line = Line::new(at(l.pos), at(tip));
            d.add_entity(on(MARKERS_LAYER, EntityType::Line(line)));
        }
    }
    for ring in localizable_rings(build)? {
        let poly = LwPolyline {
            flags: 1,
            vertices: ring
                .iter()
                .map(|p| LwPolylineVertex {
                    x: p.x * s,
                    y: p.y * s,
                    ..Default::default()
                })
                .collect(),
            ..Default::default()
        };
        d.add_entity(on(AREA_LAYER, EntityType::LwPolyline(poly)));
    }
    let mut out = Vec::new();
    d.save(&mut out)
        .map_err(|e| Error::Internal(format!("markers.dxf: {e}")))?;
    Ok(out)
}

/// The rings (outer boundaries and holes) of the cells localizable in some
/// orientation, in scene units, one 4-connected component at a time.
pub fn localizable_rings(build: &Build) -> Result<Vec<Vec<DVec2>>> {
    let g = &build.layers.grid;
    let (nx, ny) = (g.nx, g.ny);
    let cells = nx * ny;
    // Image order (row 0 at the top), as the map's outline takes it.
    let mut mask = vec![false; cells];
    for layer in build.localizable.chunks_exact(cells) {
        for (i, row) in layer.chunks_exact(nx).enumerate() {
            for (j, &v) in row.iter().enumerate() {
                if v != 0 {
                    mask[(ny - 1 - i) * nx + j] = true;
                }
            }
        }
    }
    let (labels, sizes) = crate::map::outline::components(&mask, nx, ny);
    // Each component's box of image rows and columns, so that outlining
    // it costs its box, not the grid.
    let mut boxes = vec![(usize::MAX, usize::MAX, 0, 0); sizes.len()];
    for (k, &l) in labels.iter().enumerate() {
        if l > 0 {
            let b = &mut boxes[l as usize];
            let (r, c) = (k / nx, k % nx);
            *b = (b.0.min(r), b.1.min(c), b.2.max(r), b.3.max(c));
        }
    }
    let mut rings = Vec::new();
    for (id, &(r0, c0, r1, c1)) in boxes.iter().enumerate().skip(1) {
        let (w, h) = (c1 - c0 + 1, r1 - r0 + 1);
        let region: Vec<bool> = (r0..=r1)
            .flat_map(|r| (c0..=c1).map(move |c| (r, c)))
            .map(|(r, c)| labels[r * nx + c] as usize == id)
            .collect();
        // The box's lower-left corner: its bottom image row is grid row
        // ny - 1 - r1.
        let origin = g.origin + glam::DVec2::new(c0 as f64, (ny - 1 - r1) as f64) * g.h;
        let o = crate::map::outline::outline(&region, w, h, g.h, origin)?;
        rings.push(o.workspace.outer);
        rings.extend(o.workspace.holes);
    }
    Ok(rings)
}
