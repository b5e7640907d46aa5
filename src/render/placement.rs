//! The optimiser's placement picture: each cell coloured by the share of
//! orientations in which it is localizable (grey: none; over a map, the
//! map shows there), the walls, every marker labelled without overlaps, a
//! title, and a key listing the chosen markers with their coordinates and
//! a scale bar; the scene's regions of interest (polygons outlined, masks'
//! cells tinted, each named), the mount zones (green: markers only
//! there; orange: never there) and the route of `--route` with its poses,
//! when there are any. Markers already installed (`optimize --existing`:
//! the first of the placement) are white squares, the markers added red
//! dots, each kind counted in the key. Returns a canvas; never writes
//! files.

use super::backdrop;
use super::canvas::Canvas;
use super::colour::{BLACK, BLUE, Color, GREY, WHITE, ramp};
use super::layout::{Legend, figure, scale_legend};
use crate::engine::Build;
use crate::grid::Grid;
use crate::map::Pixel;
use crate::map::backdrop::Backdrop;
use crate::scene::{MountZones, Roi, RoiShape, Scene};
use glam::DVec2;

/// Pixels along the longer side of the map, and its margin.
const MAP_PIXELS: u32 = 560;
const MAP_MARGIN: u32 = 24;

/// Regions of interest: outlines, a mask's tint and the names.
const ROI: Color = [225, 0, 140];
/// Mount zones (markers only there) and no-mount zones (never there).
const MOUNT: Color = [0, 150, 60];
const NO_MOUNT: Color = [235, 120, 0];
/// Weight of the tint over a mask's cells.
const ROI_TINT: f32 = 0.4;
/// Widths of a region's outline and of the white halo under it, pixels.
const ROI_W: f64 = 2.5;
const HALO_W: f64 = 5.0;
/// The route: its width and the heading arrows at its poses, pixels.
const ROUTE_W: f64 = 2.5;
const ARROW: f64 = 14.0;

/// A placement of `scene`'s landmarks with its build, under `title`, over
/// the map of a map-based scene; `route`: the poses `[x, y, theta_deg]` of
/// the route the optimiser was given, drawn as a polyline.
pub fn placement(
    scene: &Scene,
    build: &Build,
    title: &str,
    map: Option<&Backdrop>,
    route: Option<&[[f64; 3]]>,
) -> Canvas {
    placement_kept(scene, build, title, (map, route), 0)
}

/// [`placement`] of a placement whose first `existing` landmarks were
/// already installed (`optimize --existing`), drawn apart from the others.
pub fn placement_kept(
    scene: &Scene,
    build: &Build,
    title: &str,
    (map, route): (Option<&Backdrop>, Option<&[[f64; 3]]>),
    existing: usize,
) -> Canvas {
    let g = &build.layers.grid;
    let (lo, hi) = scene.workspace.bbox();
    let pixels = backdrop::picture_pixels(MAP_PIXELS, g, map.is_some());
    let mut c = Canvas::new(lo, hi, pixels, MAP_MARGIN);
    if let Some(b) = map {
        backdrop::draw(&mut c, b);
    }
    let cells = g.cells();
    c.raster_cells(g, |cidx| {
        let n = (0..g.layers)
            .filter(|&k| build.localizable[k * cells + cidx] != 0)
            .count();
        if n > 0 {
            Some(ramp(n as f64 / g.layers as f64))
        } else if map.is_some() {
            None
        } else if scene
            .workspace
            .contains(g.cell_center(cidx / g.nx, cidx % g.nx))
        {
            Some(GREY)
        } else {
            Some(WHITE)
        }
    });
    // Without the free cells, the map's free pixels stand for W under a
    // mask's tint (the region taken is a part of them).
    let on_free = |cell: usize| {
        map.is_none_or(|b| b.class_at(g.cell_center(cell / g.nx, cell % g.nx)) == Some(Pixel::Free))
    };
    let names = draw_rois(&mut c, g, &scene.roi, &on_free);
    let zone_names = draw_zones(&mut c, g, &scene.mount_zones, &on_free);
    c.workspace(&scene.workspace, if map.is_some() { 1.0 } else { 2.0 });
    if let Some(r) = route {
        draw_route(&mut c, r);
    }
    let pts = scene.landmark_positions();
    let labels: Vec<String> = (0..pts.len()).map(|b| scene.landmark_label(b)).collect();
    c.landmarks_kept(&pts, &labels, existing);
    draw_roi_names(&mut c, &names);
    for (p, n, colour) in &zone_names {
        c.label(*p, n, *colour);
    }
    let mut legend = vec![
        Legend::Heading("Orientations in which".into()),
        Legend::Heading("the cell is localizable".into()),
        Legend::Bar(ramp, vec![(0.0, "few".into()), (1.0, "all".into())]),
    ];
    if map.is_some() {
        legend.extend(backdrop::legend());
    } else {
        legend.push(Legend::Swatch(GREY, "none".into()));
    }
    legend.extend(roi_legend(&scene.roi));
    legend.extend(zone_legend(&scene.mount_zones));
    if route.is_some() {
        legend.extend(route_legend());
    }
    legend.extend(scale_legend(&c));
    legend.extend(marker_table(&labels, &pts, existing));
    figure(title, &[], &c, &legend)
}

/// The key's table of the chosen markers: name and position; with markers
/// already installed (the first `existing`), how many of each kind and
/// how each is drawn.
fn marker_table(labels: &[String], pts: &[glam::DVec2], existing: usize) -> Vec<Legend> {
    let mut v = vec![Legend::Gap];
    if existing == 0 {
        v.push(Legend::Heading(format!(
            "Markers (red dots): {}",
            pts.len()
        )));
    } else {
        let added = pts.len().saturating_sub(existing);
        v.push(Legend::Heading(format!("Markers: {}", pts.len())));
        v.push(Legend::Swatch(
            WHITE,
            format!("existing (squares): {existing}"),
        ));
        v.push(Legend::Swatch(
            super::colour::RED,
            format!("new (red dots): {added}"),
        ));
    }
    if pts.len() > super::canvas::MAX_LABELLED {
        v.push(Legend::Text(
            "the placement's markers.csv lists them".into(),
        ));
        return v;
    }
    for (b, (l, p)) in labels.iter().zip(pts).enumerate() {
        let kind = match (existing, b < existing) {
            (0, _) => "",
            (_, true) => " existing",
            (_, false) => " new",
        };
        v.push(Legend::Text(format!("{l}: ({:.2}, {:.2}){kind}", p.x, p.y)));
    }
    v
}

/// Draws the regions of interest on `c` over `grid`: each polygon outlined
/// over a white halo, each mask's cells (centre on a pixel that matters,
/// and `free(cell)`: what the `roi` objective counts) tinted. Returns
/// where each named region's name goes, for [`draw_roi_names`] once the
/// markers are drawn.
pub(super) fn draw_rois(
    c: &mut Canvas,
    grid: &Grid,
    rois: &[Roi],
    free: &dyn Fn(usize) -> bool,
) -> Vec<(DVec2, String)> {
    draw_regions(c, grid, rois, free, ROI)
}

/// [`draw_rois`] in colour `colour`.
fn draw_regions(
    c: &mut Canvas,
    grid: &Grid,
    rois: &[Roi],
    free: &dyn Fn(usize) -> bool,
    colour: Color,
) -> Vec<(DVec2, String)> {
    let mut names = Vec::new();
    for r in rois {
        let anchor = match &r.shape {
            RoiShape::Polygon(ring) => {
                c.ring(ring, HALO_W, WHITE);
                c.ring(ring, ROI_W, colour);
                ring.iter().copied().max_by(|a, b| a.y.total_cmp(&b.y))
            }
            RoiShape::Mask(_) => tint_cells(c, grid, r, free, colour),
        };
        if let (Some(p), Some(n)) = (anchor, &r.name) {
            names.push((p, n.clone()));
        }
    }
    names
}

/// No-mount zones (orange) and mount zones (green) where the optimiser may
/// put markers: outlined, or a mask's cells tinted; names returned as
/// [`draw_rois`] returns them.
pub(super) fn draw_zones(
    c: &mut Canvas,
    grid: &Grid,
    zones: &MountZones,
    free: &dyn Fn(usize) -> bool,
) -> Vec<(DVec2, String, Color)> {
    let with = |names: Vec<(DVec2, String)>, colour: Color| {
        names.into_iter().map(move |(p, n)| (p, n, colour))
    };
    let mut names: Vec<_> =
        with(draw_regions(c, grid, &zones.allowed, free, MOUNT), MOUNT).collect();
    names.extend(with(
        draw_regions(c, grid, &zones.forbidden, free, NO_MOUNT),
        NO_MOUNT,
    ));
    names
}

/// The key's entries for the mount zones (none without any).
pub(super) fn zone_legend(zones: &MountZones) -> Vec<Legend> {
    let mut v = Vec::new();
    if zones.is_empty() {
        return v;
    }
    v.push(Legend::Gap);
    v.push(Legend::Heading("Where markers may go".into()));
    if !zones.allowed.is_empty() {
        v.push(Legend::Swatch(
            MOUNT,
            format!("mount zone ({}): only inside", zones.allowed.len()),
        ));
    }
    if !zones.forbidden.is_empty() {
        v.push(Legend::Swatch(
            NO_MOUNT,
            format!("no-mount zone ({}): never", zones.forbidden.len()),
        ));
    }
    v
}

/// Tints the cells of `grid` whose centre is in the region `r` and that
/// are `free`; returns the centre of the topmost such cell.
fn tint_cells(
    c: &mut Canvas,
    grid: &Grid,
    r: &Roi,
    free: &dyn Fn(usize) -> bool,
    colour: Color,
) -> Option<DVec2> {
    let inside: Vec<bool> = (0..grid.cells())
        .map(|x| r.contains(grid.cell_center(x / grid.nx, x % grid.nx)) && free(x))
        .collect();
    let top = (0..grid.cells())
        .rev()
        .find(|&x| inside[x])
        .map(|x| grid.cell_center(x / grid.nx, x % grid.nx))?;
    let (w, h) = (c.width() as i64, c.img_height() as i64);
    for y in 0..h {
        for x in 0..w {
            if c.cell_at(grid, x, y).is_some_and(|cell| inside[cell]) {
                c.blend(x, y, colour, ROI_TINT);
            }
        }
    }
    Some(top)
}

/// The regions' names, clear of the markers and labels drawn so far.
pub(super) fn draw_roi_names(c: &mut Canvas, names: &[(DVec2, String)]) {
    for (p, n) in names {
        c.label(*p, n, ROI);
    }
}

/// The key's entries for the regions of interest (none without any).
pub(super) fn roi_legend(rois: &[Roi]) -> Vec<Legend> {
    if rois.is_empty() {
        return Vec::new();
    }
    let polygons = rois.iter().filter(|r| r.polygon().is_some()).count();
    let masks = rois.len() - polygons;
    let mut v = vec![
        Legend::Gap,
        Legend::Heading(format!("Regions of interest: {}", rois.len())),
    ];
    if polygons > 0 {
        v.push(Legend::Swatch(ROI, "outline: a polygon".into()));
    }
    if masks > 0 {
        v.push(Legend::Swatch(
            super::colour::lighten(ROI, 1.0 - ROI_TINT as f64),
            "tint: a mask's cells".into(),
        ));
    }
    v.push(Legend::Text("(what the roi objective".into()));
    v.push(Legend::Text("counts: cell centres in W)".into()));
    v
}

/// The route as a polyline over a white halo, a dot and a heading arrow at
/// each pose.
fn draw_route(c: &mut Canvas, poses: &[[f64; 3]]) {
    let px: Vec<(f64, f64)> = poses.iter().map(|p| c.px(DVec2::new(p[0], p[1]))).collect();
    if px.len() >= 2 {
        c.polyline_px(&px, ROUTE_W + 2.5, WHITE);
        c.polyline_px(&px, ROUTE_W, BLUE);
    }
    for (at, p) in px.iter().zip(poses) {
        c.disk_px(at.0, at.1, 3.0, BLACK);
        c.arrow_px(*at, p[2].to_radians(), ARROW, 1.5, BLACK);
    }
}

/// The key's entries for the route.
fn route_legend() -> Vec<Legend> {
    vec![
        Legend::Gap,
        Legend::Swatch(BLUE, "the route (--route)".into()),
        Legend::Text("arrows: heading at each".into()),
        Legend::Text("pose of the route file".into()),
    ]
}
