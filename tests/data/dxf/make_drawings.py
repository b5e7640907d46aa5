"""Writes the DXF test drawings of tests/all/dxf.rs with ezdxf, a DXF writer
independent of locspace-gpu and of the `dxf` crate it reads with, and beside
each drawing the exact obstacle geometry as ezdxf itself evaluates it.

Run from the repository root (needs `pip install ezdxf`; the outputs are
committed, so the tests never need Python):

    python3 tests/data/dxf/make_drawings.py

Writes, in tests/data/dxf/:
- hall_mm.dxf: a 40 x 25 m hall in millimetres ($INSUNITS 4): outer walls a
  closed LWPOLYLINE, an inner room as four LINEs (a door gap in its south
  wall), a RACK block (base point at its centre; its outline, a divider and
  two nested POST blocks, all on layer 0 so that they take the INSERT's
  layer) inserted four times with rotation, scale and a mirror, six CIRCLE
  columns; a door ARC and leaf, TEXT, MTEXT, a column grid LINE across the
  hall and a dimension on layers that are not obstacles (and a TEXT on the
  RACKS layer, which is no obstacle either).
- hall_mm_binary.dxf: the same drawing saved as binary DXF.
- hall_mm_curves.csv, shapes_cm_curves.csv: the obstacle geometry as ezdxf
  evaluates it (INSERTs exploded by ezdxf's own virtual_entities): `seg,x0,
  y0,x1,y1,clearance` rows in drawing units. A straight entity is one exact
  segment (clearance: half its drawn width). A curve is cut into chords
  until ezdxf's evaluation of the curve at 16 points inside each chord lies
  within 0.02 mm of it (0.02 drawing units in the hall, 0.002 in shapes); clearance is that measured deviation times 1.5
  (plus half the drawn width), so the true curve lies within `clearance`
  of its chords.
- shapes_cm.dxf: a 10 x 6 m room in centimetres ($INSUNITS 5) with rounded
  corners (LWPOLYLINE bulges), a full ELLIPSE, an elliptical arc, an open
  cubic SPLINE, a rational quadratic SPLINE, a closed 2D POLYLINE with a
  bulge, a LWPOLYLINE 20 cm wide, a BOLLARD block (CIRCLE and ARC)
  inserted mirrored (extrusion (0, 0, -1)), rotated and scaled, and nested,
  and a CIRCLE and a LWPOLYLINE (with an elevation) in a tilted plane.
"""

import math
import os

import ezdxf
from ezdxf.math import Vec3

HERE = os.path.dirname(os.path.abspath(__file__))
OBSTACLES = {"WALLS", "RACKS", "COLUMNS"}


def hall():
    doc = ezdxf.new("R2013", setup=True)
    doc.header["$INSUNITS"] = 4  # millimetres
    for name in ["WALLS", "RACKS", "COLUMNS", "DOORS", "TEXT", "GRID", "DIMS"]:
        doc.layers.add(name)
    msp = doc.modelspace()
    msp.add_lwpolyline(
        [(0, 0), (40000, 0), (40000, 25000), (0, 25000)],
        close=True,
        dxfattribs={"layer": "WALLS"},
    )
    # The inner room: west, north, east walls whole, the south wall from the
    # east corner to x = 29500 (a 1.5 m door gap at x 28000..29500).
    for a, b in [
        ((28000, 15000), (28000, 23000)),
        ((28000, 23000), (38000, 23000)),
        ((38000, 23000), (38000, 15000)),
        ((38000, 15000), (29500, 15000)),
    ]:
        msp.add_line(a, b, dxfattribs={"layer": "WALLS"})
    msp.add_arc((29500, 15000), 1500, 90, 180, dxfattribs={"layer": "DOORS"})
    msp.add_line((29500, 15000), (29500, 16500), dxfattribs={"layer": "DOORS"})

    post = doc.blocks.new("POST", base_point=(0, 0))
    post.add_lwpolyline(
        [(-100, -100), (100, -100), (100, 100), (-100, 100)],
        close=True,
        dxfattribs={"layer": "0"},
    )
    rack = doc.blocks.new("RACK", base_point=(4000, 600))
    rack.add_lwpolyline(
        [(0, 0), (8000, 0), (8000, 1200), (0, 1200)], close=True, dxfattribs={"layer": "0"}
    )
    rack.add_line((0, 600), (8000, 600), dxfattribs={"layer": "0"})
    rack.add_blockref("POST", (-300, 600), dxfattribs={"layer": "0"})
    rack.add_blockref("POST", (8300, 600), dxfattribs={"layer": "0"})
    for loc, rot, sx, sy in [
        ((9000, 4000), 0, 1, 1),
        ((9000, 8000), 0, -1.25, 1),
        ((21000, 7000), 90, 1, 1),
        ((13000, 18000), 30, 0.75, 0.75),
    ]:
        msp.add_blockref(
            "RACK",
            loc,
            dxfattribs={"layer": "RACKS", "rotation": rot, "xscale": sx, "yscale": sy},
        )
    for c in [(5000, 12500), (15000, 12500), (25000, 12500), (34000, 9000), (5000, 20000), (24000, 20000)]:
        msp.add_circle(c, 250, dxfattribs={"layer": "COLUMNS"})
    msp.add_text("HALL A", height=500, dxfattribs={"layer": "TEXT", "insert": (1000, 23500)})
    msp.add_text("R1", height=300, dxfattribs={"layer": "RACKS", "insert": (9000, 4100)})
    msp.add_mtext("Reflectors at 2.4 m", dxfattribs={"layer": "TEXT", "insert": (30000, 24000)})
    msp.add_line((-1000, 12500), (41000, 12500), dxfattribs={"layer": "GRID"})
    dim = msp.add_linear_dim(
        base=(0, -1500), p1=(0, 0), p2=(40000, 0), dimstyle="EZDXF", dxfattribs={"layer": "DIMS"}
    )
    dim.render()
    doc.saveas(os.path.join(HERE, "hall_mm.dxf"))
    doc.saveas(os.path.join(HERE, "hall_mm_binary.dxf"), fmt="bin")
    return doc


def shapes():
    doc = ezdxf.new("R2013", setup=True)
    doc.header["$INSUNITS"] = 5  # centimetres
    for name in ["WALLS", "OBSTACLES", "NOTES"]:
        doc.layers.add(name)
    msp = doc.modelspace()
    b = math.tan(math.radians(90) / 4)  # a quarter turn: bulge = tan(angle / 4)
    msp.add_lwpolyline(
        [
            (50, 0, 0, 0, 0),
            (950, 0, 0, 0, b),
            (1000, 50, 0, 0, 0),
            (1000, 550, 0, 0, b),
            (950, 600, 0, 0, 0),
            (50, 600, 0, 0, b),
            (0, 550, 0, 0, 0),
            (0, 50, 0, 0, b),
        ],
        format="xyseb",
        close=True,
        dxfattribs={"layer": "WALLS"},
    )
    msp.add_ellipse((300, 420), major_axis=(100, 0), ratio=0.4, dxfattribs={"layer": "OBSTACLES"})
    msp.add_ellipse(
        (700, 150), major_axis=(0, 80), ratio=0.5, start_param=0, end_param=math.pi,
        dxfattribs={"layer": "OBSTACLES"},
    )
    msp.add_open_spline(
        [(550, 300), (600, 450), (700, 250), (800, 450), (850, 300)],
        degree=3,
        dxfattribs={"layer": "OBSTACLES"},
    )
    msp.add_rational_spline(
        [(100, 100), (200, 100), (200, 200)],
        weights=[1, math.sqrt(0.5), 1],
        degree=2,
        dxfattribs={"layer": "OBSTACLES"},
    )
    msp.add_polyline2d(
        [(450, 80, 0, 0, 0), (550, 80, 0, 0, 1)], format="xyseb", close=True,
        dxfattribs={"layer": "OBSTACLES"},
    )
    msp.add_lwpolyline(
        [(100, 500), (250, 500)], dxfattribs={"layer": "WALLS", "const_width": 20}
    )
    bollard = doc.blocks.new("BOLLARD", base_point=(0, 0))
    bollard.add_circle((0, 0), 15, dxfattribs={"layer": "0"})
    bollard.add_arc((0, 0), 30, 200, 340, dxfattribs={"layer": "0"})
    pair = doc.blocks.new("PAIR", base_point=(0, 0))
    pair.add_blockref("BOLLARD", (0, 0), dxfattribs={"layer": "0"})
    pair.add_blockref("BOLLARD", (80, 0), dxfattribs={"layer": "0", "rotation": 90})
    msp.add_blockref(
        "BOLLARD", (-800, 100), dxfattribs={"layer": "OBSTACLES", "extrusion": (0, 0, -1)}
    )
    msp.add_blockref(
        "BOLLARD", (150, 260), dxfattribs={"layer": "OBSTACLES", "rotation": 45, "xscale": 2, "yscale": 2}
    )
    msp.add_blockref(
        "PAIR", (400, 250), dxfattribs={"layer": "OBSTACLES", "rotation": -30, "xscale": 1.5, "yscale": 1.5}
    )
    # Tilted extrusions (the arbitrary axis algorithm): a circle that is an
    # ellipse in plan, and a triangle with an elevation, both placed by
    # their world centre.
    from ezdxf.math import OCS
    tilt = Vec3(0.3, 0.5, 0.81).normalize()
    ocs = OCS(tilt)
    c = ocs.from_wcs(Vec3(880, 520, 0))
    msp.add_circle(c, 30, dxfattribs={"layer": "OBSTACLES", "extrusion": tilt})
    t = ocs.from_wcs(Vec3(450, 540, 0))
    msp.add_lwpolyline(
        [(t.x - 30, t.y - 20), (t.x + 30, t.y - 20), (t.x, t.y + 30)],
        close=True,
        dxfattribs={"layer": "OBSTACLES", "extrusion": tilt, "elevation": t.z},
    )
    msp.add_text("shapes", height=20, dxfattribs={"layer": "NOTES", "insert": (20, 20)})
    doc.saveas(os.path.join(HERE, "shapes_cm.dxf"))
    return doc


def chords(f, t0, t1, out, tol):
    """Cuts f over [t0, t1] into chords within tol (drawing units) of the
    curve as ezdxf evaluates it; appends (a, b, measured deviation)."""
    a, b = f(t0), f(t1)
    dev = 0.0
    for k in range(1, 17):
        p = f(t0 + (t1 - t0) * k / 17)
        dev = max(dev, dist_to_segment(p, a, b))
    if dev > tol and t1 - t0 > 1e-9:
        m = 0.5 * (t0 + t1)
        chords(f, t0, m, out, tol)
        chords(f, m, t1, out, tol)
    else:
        out.append((a, b, dev))


def dist_to_segment(p, a, b):
    d = b - a
    n = d.magnitude_square
    t = 0.0 if n == 0 else max(0.0, min(1.0, (p - a).dot(d) / n))
    return (p - (a + d * t)).magnitude


def geometry(e, rows, tol, half_width=0.0):
    """Exact rows of a model-space entity, INSERTs exploded by ezdxf."""
    t = e.dxftype()
    if t == "INSERT":
        for v in e.virtual_entities():
            geometry(v, rows, tol)
    elif t == "LINE":
        rows.append((Vec3(e.dxf.start), Vec3(e.dxf.end), half_width))
    elif t in ("LWPOLYLINE", "POLYLINE"):
        w = e.dxf.const_width / 2 if t == "LWPOLYLINE" and e.dxf.hasattr("const_width") else 0.0
        for v in e.virtual_entities():  # LINEs and ARCs, in WCS
            geometry(v, rows, tol, w)
    elif t in ("ARC", "CIRCLE"):
        centre, r = Vec3(e.dxf.center), e.dxf.radius
        if t == "CIRCLE":
            a0, a1 = 0.0, 360.0
        else:
            a0, a1 = e.dxf.start_angle, e.dxf.end_angle
            if a1 < a0:
                a1 += 360.0
        ocs = e.ocs()
        f = lambda a: ocs.to_wcs(centre + Vec3.from_deg_angle(a, r))
        add_curve(f, a0, a1, rows, tol, half_width)
    elif t == "ELLIPSE":
        ce = e.construction_tool()
        s, end = ce.start_param, ce.end_param
        if end <= s:
            end += 2 * math.pi
        f = lambda u: next(iter(ce.vertices([u])))
        add_curve(f, s, end, rows, tol, half_width)
    elif t == "SPLINE":
        bs = e.construction_tool()
        f = lambda u: Vec3(bs.point(u))
        add_curve(f, 0.0, bs.max_t, rows, tol, half_width)
    elif t in ("TEXT", "MTEXT", "DIMENSION"):
        pass
    else:
        raise SystemExit(f"no exact geometry for {t}")


def add_curve(f, t0, t1, rows, tol, half_width):
    out = []
    n = 64
    for k in range(n):
        chords(f, t0 + (t1 - t0) * k / n, t0 + (t1 - t0) * (k + 1) / n, out, tol)
    for a, b, dev in out:
        rows.append((a, b, 1.5 * dev + half_width))


def write_curves(doc, layers, name, tol):
    rows = []
    for e in doc.modelspace():
        if e.dxf.layer.upper() in layers:
            geometry(e, rows, tol)
    with open(os.path.join(HERE, name), "w") as f:
        f.write("seg,x0,y0,x1,y1,clearance\n")
        for a, b, c in rows:
            f.write(f"seg,{a.x:.6f},{a.y:.6f},{b.x:.6f},{b.y:.6f},{c:.6f}\n")


if __name__ == "__main__":
    write_curves(hall(), OBSTACLES, "hall_mm_curves.csv", 0.02)  # mm
    write_curves(shapes(), {"WALLS", "OBSTACLES"}, "shapes_cm_curves.csv", 0.002)  # cm
