//! The drawing's entities as obstacle geometry: the model space's entities
//! on the obstacle layers, block references (INSERT, with MINSERT arrays)
//! followed through their blocks with every transformation composed, each
//! entity projected onto the XY plane in metres and flattened (curves.rs).
//!
//! DXF reference (Autodesk, DXF Reference, "ENTITIES Section" and "Object
//! Coordinate Systems (OCS)"): LINE, 3D POLYLINE, SPLINE and ELLIPSE give
//! world coordinates; LWPOLYLINE, 2D POLYLINE, CIRCLE, ARC, SOLID, TRACE
//! and INSERT give coordinates in the object coordinate system of their
//! extrusion direction N, whose axes come from the arbitrary axis
//! algorithm (Ax = Wy x N when |Nx| and |Ny| are below 1/64, else Wz x N;
//! Ay = N x Ax). A polyline vertex's bulge is tan(angle / 4) of the arc to
//! the next vertex, counter-clockwise when positive. An INSERT maps its
//! block as OCS(N) T(insertion point) Rz(rotation) S(x, y, z scale)
//! T(-block base point); a MINSERT's array offsets (column and row
//! spacing) are rotated but not scaled. An entity of a block on layer "0"
//! takes the layer of the INSERT that draws it.
//!
//! Owns which entity types are obstacles, which are ignored (text,
//! dimensions, points: nothing a sight line stops at) and which are
//! refused (construction lines, solids, proxies: explode them first).

use super::curves;
use crate::error::{Error, Result};
use dxf::entities::{Entity, EntityType};
use glam::{DAffine3, DMat3, DVec2, DVec3};
use std::collections::{BTreeMap, HashMap, HashSet};

/// Most chords a drawing may be cut into.
const MAX_CHORDS: usize = 20_000_000;
/// Deepest nesting of block references.
const MAX_NESTING: usize = 64;
/// Most copies one MINSERT may draw.
const MAX_ARRAY: usize = 100_000;

/// The obstacle layers.
pub(super) struct Layers {
    /// As the drawing spells them.
    pub names: Vec<String>,
    upper: HashSet<String>,
}

impl Layers {
    fn has(&self, layer: &str) -> bool {
        self.upper.contains(&layer.to_uppercase())
    }
}

/// A chain of chords in metres, and how far the drawn entity may lie from
/// it (flattening error plus half the drawn width).
pub(super) struct Stroke {
    pub points: Vec<DVec2>,
    pub widen: f64,
    /// Index into [`Geometry::sources`].
    pub source: usize,
}

impl Stroke {
    pub fn segments(&self) -> usize {
        self.points.len().saturating_sub(1).max(1)
    }
}

/// What the obstacle layers hold.
pub(super) struct Geometry {
    pub strokes: Vec<Stroke>,
    /// Each drawn entity in words (type, handle, layer, block), for
    /// messages.
    pub sources: Vec<String>,
    pub counts: BTreeMap<&'static str, usize>,
    pub ignored: BTreeMap<&'static str, usize>,
}

impl Geometry {
    /// The bounding box of the strokes' points, if any.
    pub fn extent(&self) -> Option<(DVec2, DVec2)> {
        let mut it = self.strokes.iter().flat_map(|s| s.points.iter().copied());
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }
}

/// Every layer the drawing names: its layer table's and any its entities
/// use, table order first.
fn drawing_layers(d: &dxf::Drawing) -> Vec<String> {
    let mut seen = HashSet::new();
    let mut names = Vec::new();
    let mut add = |n: &str| {
        if seen.insert(n.to_uppercase()) {
            names.push(n.to_string());
        }
    };
    for l in d.layers() {
        add(&l.name);
    }
    for e in d.entities() {
        add(&e.common.layer);
    }
    for b in d.blocks() {
        for e in &b.entities {
            add(&e.common.layer);
        }
    }
    names
}

/// The layers asked for, found without regard to case; `None`: all.
pub(super) fn choose_layers(
    d: &dxf::Drawing,
    wanted: Option<&[String]>,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<Layers> {
    let all = drawing_layers(d);
    let names = match wanted {
        None => all,
        Some(w) => {
            let mut names = Vec::new();
            for name in w {
                match all.iter().find(|a| {
                    a.eq_ignore_ascii_case(name) || a.to_uppercase() == name.to_uppercase()
                }) {
                    Some(a) => names.push(a.clone()),
                    None => {
                        return Err(invalid(
                            "dxf_layers",
                            format!(
                                "the layer \"{name}\" is not in the drawing, whose layers are {}; give layers of these",
                                all.iter()
                                    .map(|a| format!("\"{a}\""))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        ));
                    }
                }
            }
            names
        }
    };
    let upper = names.iter().map(|n| n.to_uppercase()).collect();
    Ok(Layers { names, upper })
}

/// The DXF type name of an entity.
fn kind(e: &EntityType) -> &'static str {
    use EntityType as T;
    match e {
        T::Face3D(_) => "3DFACE",
        T::Solid3D(_) => "3DSOLID",
        T::ProxyEntity(_) => "ACAD_PROXY_ENTITY",
        T::Arc(_) => "ARC",
        T::ArcAlignedText(_) => "ARCALIGNEDTEXT",
        T::AttributeDefinition(_) => "ATTDEF",
        T::Attribute(_) => "ATTRIB",
        T::Body(_) => "BODY",
        T::Circle(_) => "CIRCLE",
        T::RotatedDimension(_)
        | T::RadialDimension(_)
        | T::DiameterDimension(_)
        | T::AngularThreePointDimension(_)
        | T::OrdinateDimension(_) => "DIMENSION",
        T::Ellipse(_) => "ELLIPSE",
        T::Helix(_) => "HELIX",
        T::Image(_) => "IMAGE",
        T::Insert(_) => "INSERT",
        T::Leader(_) => "LEADER",
        T::Light(_) => "LIGHT",
        T::Line(_) => "LINE",
        T::LwPolyline(_) => "LWPOLYLINE",
        T::MLine(_) => "MLINE",
        T::MText(_) => "MTEXT",
        T::OleFrame(_) => "OLEFRAME",
        T::Ole2Frame(_) => "OLE2FRAME",
        T::ModelPoint(_) => "POINT",
        T::Polyline(_) => "POLYLINE",
        T::Ray(_) => "RAY",
        T::Region(_) => "REGION",
        T::RText(_) => "RTEXT",
        T::Section(_) => "SECTION",
        T::Seqend(_) => "SEQEND",
        T::Shape(_) => "SHAPE",
        T::Solid(_) => "SOLID",
        T::Spline(_) => "SPLINE",
        T::Text(_) => "TEXT",
        T::Tolerance(_) => "TOLERANCE",
        T::Trace(_) => "TRACE",
        T::DgnUnderlay(_) | T::DwfUnderlay(_) | T::PdfUnderlay(_) => "UNDERLAY",
        T::Vertex(_) => "VERTEX",
        T::Wipeout(_) => "WIPEOUT",
        T::XLine(_) => "XLINE",
    }
}

/// Entities that are no obstacle: annotation, references to other files,
/// pieces of other entities.
const IGNORED: &[&str] = &[
    "ARCALIGNEDTEXT",
    "ATTDEF",
    "ATTRIB",
    "DIMENSION",
    "IMAGE",
    "LEADER",
    "LIGHT",
    "MTEXT",
    "OLEFRAME",
    "OLE2FRAME",
    "POINT",
    "RTEXT",
    "SECTION",
    "SEQEND",
    "SHAPE",
    "TEXT",
    "TOLERANCE",
    "UNDERLAY",
    "VERTEX",
    "WIPEOUT",
];

/// A piece of drawn geometry in its entity's coordinates (3D), before the
/// block references' transformations and the projection.
enum Piece {
    /// A polygonal chain.
    Chain(Vec<DVec3>),
    /// c + a cos t + b sin t, t from t0 to t1.
    Conic {
        c: DVec3,
        a: DVec3,
        b: DVec3,
        t0: f64,
        t1: f64,
    },
    /// A NURBS curve (checked by [`curves::spline_problem`]).
    Spline {
        ctrl: Vec<DVec3>,
        weights: Vec<f64>,
        knots: Vec<f64>,
        degree: usize,
    },
}

/// The arbitrary axis algorithm: the OCS of extrusion `n` as a map to
/// world coordinates (columns Ax, Ay, N).
fn ocs(n: DVec3) -> DMat3 {
    let n = if n.length_squared() > 0.0 {
        n.normalize()
    } else {
        DVec3::Z
    };
    let limit = 1.0 / 64.0;
    let ax = if n.x.abs() < limit && n.y.abs() < limit {
        DVec3::Y.cross(n)
    } else {
        DVec3::Z.cross(n)
    }
    .normalize();
    let ay = n.cross(ax).normalize();
    DMat3::from_cols(ax, ay, n)
}

fn v3(p: &dxf::Point) -> DVec3 {
    DVec3::new(p.x, p.y, p.z)
}

fn vec3(v: &dxf::Vector) -> DVec3 {
    DVec3::new(v.x, v.y, v.z)
}

/// A polyline's vertices (OCS x, y; bulge) as pieces in world coordinates.
fn polyline_pieces(
    m: DMat3,
    elevation: f64,
    vertices: &[(DVec2, f64)],
    closed: bool,
) -> Vec<Piece> {
    let at = |p: DVec2| m * p.extend(elevation);
    let n = vertices.len();
    let mut pieces = Vec::new();
    let mut chain: Vec<DVec3> = Vec::new();
    let edges = if closed { n } else { n.saturating_sub(1) };
    if n == 1 {
        pieces.push(Piece::Chain(vec![at(vertices[0].0)]));
    }
    for k in 0..edges {
        let (p, bulge) = vertices[k];
        let q = vertices[(k + 1) % n].0;
        if bulge == 0.0 || !bulge.is_finite() || p == q {
            if chain.is_empty() {
                chain.push(at(p));
            }
            chain.push(at(q));
            continue;
        }
        if chain.len() > 1 {
            pieces.push(Piece::Chain(std::mem::take(&mut chain)));
        }
        chain.clear();
        // The arc from p to q of included angle 4 atan(bulge): centre on
        // the chord's left (bulge > 0) at (L / 2) cot(angle / 2).
        let theta = 4.0 * bulge.atan();
        let d = q - p;
        let len = d.length();
        let mid = (p + q) * 0.5;
        let left = d.perp() / len;
        let centre = mid + left * (0.5 * len / (0.5 * theta).tan());
        let r = (p - centre).length();
        let start = (p - centre).to_angle();
        pieces.push(Piece::Conic {
            c: at(centre),
            a: m * DVec3::new(r, 0.0, 0.0),
            b: m * DVec3::new(0.0, r, 0.0),
            t0: start,
            t1: start + theta,
        });
    }
    if chain.len() > 1 {
        pieces.push(Piece::Chain(chain));
    }
    pieces
}

/// An obstacle entity's pieces and its half width (entity units), or
/// why it is refused.
fn pieces(entity: &Entity) -> std::result::Result<(Vec<Piece>, f64), String> {
    use EntityType as T;
    let explode = "explode it in the CAD program (into lines, arcs and polylines), or remove its layer from dxf_layers";
    Ok(match &entity.specific {
        T::Line(l) => (vec![Piece::Chain(vec![v3(&l.p1), v3(&l.p2)])], 0.0),
        T::Circle(c) => {
            let m = ocs(vec3(&c.normal));
            (vec![circle(m, v3(&c.center), c.radius, 0.0, std::f64::consts::TAU)], 0.0)
        }
        T::Arc(a) => {
            let m = ocs(vec3(&a.normal));
            let t0 = a.start_angle.to_radians();
            let t1 = t0 + sweep(a.end_angle.to_radians() - t0);
            (vec![circle(m, v3(&a.center), a.radius, t0, t1)], 0.0)
        }
        T::Ellipse(el) => {
            let a = vec3(&el.major_axis);
            let n = vec3(&el.normal);
            let n = if n.length_squared() > 0.0 { n.normalize() } else { DVec3::Z };
            let b = n.cross(a) * el.minor_axis_ratio;
            let t0 = el.start_parameter;
            let t1 = t0 + sweep(el.end_parameter - t0);
            (vec![Piece::Conic { c: v3(&el.center), a, b, t0, t1 }], 0.0)
        }
        T::LwPolyline(p) => {
            let m = ocs(vec3(&p.extrusion_direction));
            let vs: Vec<(DVec2, f64)> = p.vertices.iter().map(|v| (DVec2::new(v.x, v.y), v.bulge)).collect();
            let width = p
                .vertices
                .iter()
                .flat_map(|v| [v.starting_width, v.ending_width])
                .fold(p.constant_width, f64::max);
            // An LWPOLYLINE's elevation (group 38) is its OCS z.
            let z = entity.common.elevation;
            (polyline_pieces(m, z, &vs, p.flags & 1 != 0), 0.5 * width.max(0.0))
        }
        T::Polyline(p) => {
            if p.flags & (16 | 64) != 0 {
                return Err(format!("it is a polygon or polyface mesh; {explode}"));
            }
            // Spline-frame control points (vertex flag 16) are not drawn.
            let drawn: Vec<&dxf::entities::Vertex> = p.vertices().filter(|v| v.flags & 16 == 0).collect();
            let width = drawn
                .iter()
                .flat_map(|v| [v.starting_width, v.ending_width])
                .fold(p.default_starting_width.max(p.default_ending_width), f64::max);
            let closed = p.flags & 1 != 0;
            if p.flags & 8 != 0 {
                let mut pts: Vec<DVec3> = drawn.iter().map(|v| v3(&v.location)).collect();
                if closed && !pts.is_empty() {
                    pts.push(pts[0]);
                }
                (vec![Piece::Chain(pts)], 0.0)
            } else {
                let m = ocs(vec3(&p.normal));
                let vs: Vec<(DVec2, f64)> = drawn.iter().map(|v| (DVec2::new(v.location.x, v.location.y), v.bulge)).collect();
                (polyline_pieces(m, p.location.z, &vs, closed), 0.5 * width.max(0.0))
            }
        }
        T::Spline(s) => {
            if s.control_points.is_empty() {
                return Err(if s.fit_points.is_empty() {
                    "it has neither control points nor fit points".into()
                } else {
                    format!("it has fit points only ({}), whose curve CAD programs compute each their own way; save it with its control points (in the CAD program, convert the fit points to control vertices), or {explode}", s.fit_points.len())
                });
            }
            if let Some(why) = curves::spline_problem(s.control_points.len(), &s.weight_values, &s.knot_values, s.degree_of_curve) {
                return Err(why);
            }
            let piece = Piece::Spline {
                ctrl: s.control_points.iter().map(v3).collect(),
                weights: s.weight_values.clone(),
                knots: s.knot_values.clone(),
                degree: s.degree_of_curve as usize,
            };
            (vec![piece], 0.0)
        }
        T::Solid(s) => (corners(&s.extrusion_direction, [&s.first_corner, &s.second_corner, &s.fourth_corner, &s.third_corner]), 0.0),
        T::Trace(s) => (corners(&s.extrusion_direction, [&s.first_corner, &s.second_corner, &s.fourth_corner, &s.third_corner]), 0.0),
        T::Face3D(f) => {
            let pts = [&f.first_corner, &f.second_corner, &f.third_corner, &f.fourth_corner, &f.first_corner];
            (vec![Piece::Chain(pts.iter().map(|p| v3(p)).collect())], 0.0)
        }
        T::Ray(_) | T::XLine(_) => return Err("it is an infinite construction line, which no building has; remove it or its layer from dxf_layers".into()),
        _ => return Err(format!("it is not read as geometry; {explode}")),
    })
}

/// The counter-clockwise sweep from a start to an end angle that differ
/// by `d` radians: in (0, 2 pi], a whole turn when they coincide.
fn sweep(d: f64) -> f64 {
    let s = d.rem_euclid(std::f64::consts::TAU);
    if s > 0.0 { s } else { std::f64::consts::TAU }
}

/// A circle's arc in OCS `m`: centre `c` (OCS), radius `r`, angles.
fn circle(m: DMat3, c: DVec3, r: f64, t0: f64, t1: f64) -> Piece {
    Piece::Conic {
        c: m * c,
        a: m * DVec3::new(r, 0.0, 0.0),
        b: m * DVec3::new(0.0, r, 0.0),
        t0,
        t1,
    }
}

/// The outline of a SOLID or TRACE through its corners in drawing order
/// (first, second, fourth, third), in its OCS.
fn corners(n: &dxf::Vector, c: [&dxf::Point; 4]) -> Vec<Piece> {
    let m = ocs(vec3(n));
    let mut pts: Vec<DVec3> = c.iter().map(|p| m * v3(p)).collect();
    pts.push(pts[0]);
    vec![Piece::Chain(pts)]
}

/// Walks the model space into [`Geometry`], in metres (`scale` metres per
/// drawing unit), curves flattened within `tol` metres.
pub(super) fn read(
    d: &dxf::Drawing,
    layers: &Layers,
    scale: f64,
    tol: f64,
    invalid: &dyn Fn(&str, String) -> Error,
) -> Result<Geometry> {
    let blocks: HashMap<String, &dxf::Block> =
        d.blocks().map(|b| (b.name.to_uppercase(), b)).collect();
    let mut w = Walker {
        blocks,
        layers,
        tol,
        invalid,
        stack: Vec::new(),
        chords: 0,
        geometry: Geometry {
            strokes: Vec::new(),
            sources: Vec::new(),
            counts: BTreeMap::new(),
            ignored: BTreeMap::new(),
        },
    };
    let top: Vec<&Entity> = d
        .entities()
        .filter(|e| !e.common.is_in_paper_space)
        .collect();
    w.walk(&top, DAffine3::from_scale(DVec3::splat(scale)), None, "")?;
    Ok(w.geometry)
}

struct Walker<'a> {
    blocks: HashMap<String, &'a dxf::Block>,
    layers: &'a Layers,
    tol: f64,
    invalid: &'a dyn Fn(&str, String) -> Error,
    /// The blocks being drawn, outermost first.
    stack: Vec<String>,
    chords: usize,
    geometry: Geometry,
}

impl Walker<'_> {
    fn walk(
        &mut self,
        entities: &[&Entity],
        xf: DAffine3,
        inherited: Option<&str>,
        within: &str,
    ) -> Result<()> {
        for e in entities {
            let own = e.common.layer.as_str();
            let layer = match inherited {
                Some(l) if own == "0" => l,
                _ => own,
            };
            let k = kind(&e.specific);
            let name = format!("{k} {:X} on layer {layer}{within}", e.common.handle.0);
            if let EntityType::Insert(ins) = &e.specific {
                self.insert(ins, &name, xf, layer)?;
                continue;
            }
            if !self.layers.has(layer) {
                continue;
            }
            if IGNORED.contains(&k) {
                *self.geometry.ignored.entry(k).or_default() += 1;
                continue;
            }
            let (pieces, half_width) = pieces(e).map_err(|why| (self.invalid)(&name, why))?;
            *self.geometry.counts.entry(k).or_default() += 1;
            let source = self.geometry.sources.len();
            self.geometry.sources.push(name.clone());
            for p in pieces {
                self.add(p, half_width, xf, source, &name)?;
            }
        }
        Ok(())
    }

    /// Draws a block reference (every copy of a MINSERT array).
    fn insert(
        &mut self,
        ins: &dxf::entities::Insert,
        name: &str,
        xf: DAffine3,
        layer: &str,
    ) -> Result<()> {
        let Some(block) = self.blocks.get(&ins.name.to_uppercase()).copied() else {
            return Err((self.invalid)(
                name,
                format!(
                    "it draws the block \"{}\", which the drawing does not define",
                    ins.name
                ),
            ));
        };
        if block.flags & 4 != 0 {
            return Err((self.invalid)(
                name,
                format!(
                    "its block \"{}\" is an external reference ({}), which is not in this file: bind it into the drawing (XREF, Bind) and save again",
                    block.name, block.xref_path_name
                ),
            ));
        }
        if self
            .stack
            .iter()
            .any(|b| b.eq_ignore_ascii_case(&block.name))
            || self.stack.len() >= MAX_NESTING
        {
            return Err((self.invalid)(
                name,
                format!(
                    "the block \"{}\" is drawn inside itself (through {}), or nested deeper than {MAX_NESTING}",
                    block.name,
                    self.stack.join(" > ")
                ),
            ));
        }
        let (cols, rows) = (
            ins.column_count.max(1) as usize,
            ins.row_count.max(1) as usize,
        );
        if cols * rows > MAX_ARRAY {
            return Err((self.invalid)(
                name,
                format!("its array of {cols} x {rows} copies is more than {MAX_ARRAY}"),
            ));
        }
        let m = ocs(vec3(&ins.extrusion_direction));
        let rot = DMat3::from_rotation_z(ins.rotation.to_radians());
        let s = DVec3::new(ins.x_scale_factor, ins.y_scale_factor, ins.z_scale_factor);
        let base = v3(&block.base_point);
        let before = self.geometry.strokes.len();
        let within = format!(", in block {} of {name}", block.name);
        self.stack.push(block.name.clone());
        let entities: Vec<&Entity> = block.entities.iter().collect();
        for r in 0..rows {
            for c in 0..cols {
                let offset = DVec3::new(
                    c as f64 * ins.column_spacing,
                    r as f64 * ins.row_spacing,
                    0.0,
                );
                let local = DAffine3::from_mat3(m)
                    * DAffine3::from_translation(v3(&ins.location) + rot * offset)
                    * DAffine3::from_mat3(rot * DMat3::from_diagonal(s))
                    * DAffine3::from_translation(-base);
                self.walk(&entities, xf * local, Some(layer), &within)?;
            }
        }
        self.stack.pop();
        if self.geometry.strokes.len() > before {
            *self.geometry.counts.entry("INSERT").or_default() += 1;
        }
        Ok(())
    }

    /// Projects, flattens and keeps one piece.
    fn add(
        &mut self,
        piece: Piece,
        half_width: f64,
        xf: DAffine3,
        source: usize,
        name: &str,
    ) -> Result<()> {
        let point = |p: DVec3| xf.transform_point3(p).truncate();
        let vector = |v: DVec3| xf.transform_vector3(v).truncate();
        // Half the width, drawn in the entity's plane, stretched by the map.
        let m = xf.matrix3;
        let width = if half_width > 0.0 {
            half_width
                * curves::stretch(&[
                    m.x_axis.truncate(),
                    m.y_axis.truncate(),
                    m.z_axis.truncate(),
                ])
        } else {
            0.0
        };
        let mut strokes: Vec<(Vec<DVec2>, f64)> = Vec::new();
        match piece {
            Piece::Chain(pts) => strokes.push((pts.into_iter().map(point).collect(), 0.0)),
            Piece::Conic { c, a, b, t0, t1 } => {
                strokes.push(curves::conic(
                    point(c),
                    vector(a),
                    vector(b),
                    t0,
                    t1,
                    self.tol,
                ));
            }
            Piece::Spline {
                ctrl,
                weights,
                knots,
                degree,
            } => {
                let ctrl: Vec<DVec2> = ctrl.into_iter().map(point).collect();
                strokes.extend(curves::spline(&ctrl, &weights, &knots, degree, self.tol));
            }
        }
        for (points, err) in strokes {
            if points.iter().any(|p| !p.is_finite()) || !err.is_finite() || !width.is_finite() {
                return Err((self.invalid)(
                    name,
                    "its coordinates, scale factors or widths are not finite numbers".into(),
                ));
            }
            self.chords += points.len();
            if self.chords > MAX_CHORDS {
                return Err((self.invalid)(
                    name,
                    format!(
                        "the drawing's obstacle layers cut into more than {MAX_CHORDS} chords; give fewer layers (dxf_layers) or a coarser dxf_resolution"
                    ),
                ));
            }
            self.geometry.strokes.push(Stroke {
                points,
                widen: err + width,
                source,
            });
        }
        Ok(())
    }
}
