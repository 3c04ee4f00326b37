#!/usr/bin/env python3
"""Write the STL models of the slicer fixtures and their design centrelines.

Python 3 standard library only. Run from anywhere:

    python3 tests/data/slicers/make_models.py            # writes models/*.stl, models/design.json
    python3 tests/data/slicers/make_models.py --out DIR  # somewhere else (for experiments)
    python3 tests/data/slicers/make_models.py --wall 28  # another wall thickness (mm)

Every specimen is a thin wall of concrete, in millimetres, standing on z = 0: a band of constant
thickness WALL centred on a *design centreline* (the line the bead centre should follow),
extruded up to LAYERS x LAYER_HEIGHT. The slicers are set to one perimeter of a bead
BEAD_WIDTH wide (robots/ridgeback_vs087.toml, process.bead_width = 0.03 m), so each should lay
one bead per layer along the centreline. The centrelines are written, analytically, to
models/design.json (see DESIGN FORMAT below) so that tests can compare a plan with the design
rather than with the program's own output.

Geometry
--------
A centreline is sampled into points p_i with unit normals n_i (left of the direction of travel).
The wall is the band between p_i + (WALL/2) m_i and p_i - (WALL/2) m_i, where m_i is n_i at a
smooth point and the mitre vector (n_in + n_out) / (1 + n_in . n_out) at a sharp corner, so a
rectangle's outer and inner faces are rectangles again. The band is split into quadrilateral
cells between consecutive samples; cells that share an edge share its two vertices exactly,
so the mesh is watertight: top and bottom faces are the cells (two triangles each) and the
side faces are the cell edges used by one cell only. An open wall is a band whose two ends
are cut square at the centreline's end points. Junctions (the partition of `rect-partition`)
are cells of their own whose edges coincide with the ring's cells.

Curves are tessellated with the same angular step on both faces of the wall; the largest
distance of the faceted centreline from the true curve (the chord's sagitta) is written to
design.json as `tessellation_error_mm`.

DESIGN FORMAT (models/design.json)
----------------------------------
{ "units": "mm", "bead_width_mm": 30, "wall_thickness_mm": 30, "specimens": {
    NAME: { "stl": "models/NAME.stl", "description": ..., "layers": N, "layer_height_mm": 10,
            "layer_z_mm": [10, 20, ...],        # nozzle height = top of each layer
            "tessellation_error_mm": e, "triangles": n, "length_per_layer_mm": L,
            "contours": [ { "closed": true|false, "length_mm": l,
                            "corners": [[x, y], ...],   # sharp corners of the centreline
                            "primitives": [ ... ] } ] } } }
A primitive is one of
    {"type": "line", "from": [x, y], "to": [x, y]}
    {"type": "arc", "centre": [x, y], "radius": r, "start_deg": a0, "sweep_deg": s}
        (counter-clockwise for s > 0, seen from +z; x right, y up, as in G-code)
    {"type": "ellipse", "centre": [x, y], "semi_axes": [a, b]}   (a whole ellipse, axis-aligned)
The primitives of a contour follow each other end to start; a closed contour's last primitive
ends where the first starts. The same centreline holds on every layer (the walls are prisms).
"""

import argparse
import json
import math
import os
import struct
import sys

BEAD_WIDTH = 30.0  # mm, robots/ridgeback_vs087.toml [process] bead_width = 0.03 m
WALL = 30.0  # mm, wall thickness of every model (see README.md for why)
LAYER_HEIGHT = 10.0  # mm, [process] layer_height = 0.01 m
LAYERS = 10
CHORD = 5.0  # mm, target chord length on the outer face of a curved wall


# --------------------------------------------------------------------------- centrelines


def arc_points(c, r, a0_deg, sweep_deg, chord=CHORD, outer=None):
    """Points of an arc (including both ends) with the angular step that gives `chord` on a
    circle of radius `outer` (default r + WALL/2), and the normals pointing left of travel."""
    outer = outer if outer is not None else r + WALL / 2
    n = max(8, math.ceil(abs(math.radians(sweep_deg)) * outer / chord))
    pts, nrm = [], []
    for k in range(n + 1):
        a = math.radians(a0_deg + sweep_deg * k / n)
        radial = (math.cos(a), math.sin(a))
        pts.append((c[0] + r * radial[0], c[1] + r * radial[1]))
        # left of travel: towards the centre for a CCW arc, away from it for a CW arc
        s = -1.0 if sweep_deg > 0 else 1.0
        nrm.append((s * radial[0], s * radial[1]))
    step = abs(math.radians(sweep_deg)) / n
    return pts, nrm, r * (1 - math.cos(step / 2))


def left_normal(d):
    length = math.hypot(d[0], d[1])
    return (-d[1] / length, d[0] / length)


def polygon_offsets(pts, closed):
    """Mitre offset vectors (unit offset) of a polyline with sharp corners."""
    n = len(pts)
    out = []
    for i in range(n):
        has_in = closed or i > 0
        has_out = closed or i < n - 1
        if has_in:
            a, b = pts[i - 1], pts[i]
            n_in = left_normal((b[0] - a[0], b[1] - a[1]))
        if has_out:
            a, b = pts[i], pts[(i + 1) % n]
            n_out = left_normal((b[0] - a[0], b[1] - a[1]))
        if not has_in:
            n_in = n_out
        if not has_out:
            n_out = n_in
        dot = n_in[0] * n_out[0] + n_in[1] * n_out[1]
        out.append(((n_in[0] + n_out[0]) / (1 + dot), (n_in[1] + n_out[1]) / (1 + dot)))
    return out


def line_prims(pts, closed):
    prims = []
    m = len(pts) if closed else len(pts) - 1
    for i in range(m):
        prims.append({"type": "line", "from": list(pts[i]), "to": list(pts[(i + 1) % len(pts)])})
    return prims


def prim_length(p):
    if p["type"] == "line":
        return math.dist(p["from"], p["to"])
    if p["type"] == "arc":
        return abs(math.radians(p["sweep_deg"])) * p["radius"]
    if p["type"] == "ellipse":
        a, b = p["semi_axes"]
        n = 200000  # numeric perimeter
        s, prev = 0.0, (a, 0.0)
        for k in range(1, n + 1):
            t = 2 * math.pi * k / n
            q = (a * math.cos(t), b * math.sin(t))
            s += math.dist(prev, q)
            prev = q
        return s
    raise ValueError(p)


# --------------------------------------------------------------------------- mesh


class Mesh:
    """2D cells (convex polygons, any orientation) extruded from z = 0 to z = height."""

    def __init__(self):
        self.cells = []
        self.bands = []  # (centreline points, closed, left face, right face) of each band
        self.lines = []  # centrelines not made by band() (a partition's), for the ribbon variant
        self.junctions = False  # cells added by hand: no solid variant

    def band(self, pts, offs, closed, half):
        """Quad cells between consecutive samples of a centreline; offs are offset vectors."""
        left = [(p[0] + half * o[0], p[1] + half * o[1]) for p, o in zip(pts, offs)]
        right = [(p[0] - half * o[0], p[1] - half * o[1]) for p, o in zip(pts, offs)]
        n = len(pts)
        m = n if closed else n - 1
        for i in range(m):
            j = (i + 1) % n
            self.cells.append([left[i], left[j], right[j], right[i]])
        self.bands.append((pts, closed, left, right))
        return left, right

    def solid(self):
        """The footprint variant: every closed band filled up to its outer face (a slab whose
        single perimeter, inset by half a bead, is the centreline). None if the specimen has an
        open wall or a junction."""
        if self.junctions or any(not closed for _, closed, _, _ in self.bands):
            return None
        out = Mesh()
        for _, _, left, right in self.bands:
            outer = max((left, right), key=lambda p: abs(signed_area(p)))
            out.cells += triangulate(outer)
        return out

    def ribbon_triangles(self, height):
        """The ribbon variant: a zero-thickness vertical surface along every centreline (an
        open mesh, for Cura's surface mode)."""
        tris = []
        lines = [(pts, closed) for pts, closed, _, _ in self.bands] + self.lines
        for pts, closed in lines:
            n = len(pts)
            for i in range(n if closed else n - 1):
                a, b = pts[i], pts[(i + 1) % n]
                tris.append(((*a, 0.0), (*b, 0.0), (*b, height)))
                tris.append(((*a, 0.0), (*b, height), (*a, height)))
        return tris

    def triangles(self, height):
        def key(p):
            return (round(p[0], 6), round(p[1], 6))

        tris = []
        edge_count = {}
        directed = []
        for cell in self.cells:
            area = 0.0
            for i in range(len(cell)):
                a, b = cell[i], cell[(i + 1) % len(cell)]
                area += a[0] * b[1] - b[0] * a[1]
            if area < 0:
                cell = cell[::-1]
            c = [key(p) for p in cell]
            for i in range(1, len(c) - 1):
                tris.append(((*c[0], height), (*c[i], height), (*c[i + 1], height)))  # top, up
                tris.append(((*c[0], 0.0), (*c[i + 1], 0.0), (*c[i], 0.0)))  # bottom, down
            for i in range(len(c)):
                a, b = c[i], c[(i + 1) % len(c)]
                e = (min(a, b), max(a, b))
                edge_count[e] = edge_count.get(e, 0) + 1
                directed.append((a, b))
        for a, b in directed:
            if edge_count[(min(a, b), max(a, b))] == 1:  # a boundary edge: a side face
                tris.append(((*a, 0.0), (*b, 0.0), (*b, height)))
                tris.append(((*a, 0.0), (*b, height), (*a, height)))
        bad = [e for e, k in edge_count.items() if k > 2]
        if bad:
            raise RuntimeError(f"non-manifold cell edges: {bad[:3]}")
        return tris


def signed_area(poly):
    return sum(poly[i][0] * poly[(i + 1) % len(poly)][1] - poly[(i + 1) % len(poly)][0] * poly[i][1]
               for i in range(len(poly))) / 2


def triangulate(poly):
    """Triangles of a simple polygon: a fan from the centroid if it is convex (every sampled
    curve here), ear clipping otherwise (the L-shaped room's six corners)."""
    n = len(poly)
    if signed_area(poly) < 0:
        poly = poly[::-1]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    if all(cross(poly[i - 1], poly[i], poly[(i + 1) % n]) >= -1e-9 for i in range(n)):
        c = (sum(p[0] for p in poly) / n, sum(p[1] for p in poly) / n)
        return [[c, poly[i], poly[(i + 1) % n]] for i in range(n)]
    idx = list(range(n))
    tris = []
    while len(idx) > 3:
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if cross(a, b, c) <= 1e-9:
                continue
            if any(cross(a, b, poly[j]) > 0 and cross(b, c, poly[j]) > 0 and cross(c, a, poly[j]) > 0
                   for j in idx if j not in (i0, i1, i2)):
                continue
            tris.append([a, b, c])
            del idx[k]
            break
        else:
            raise RuntimeError("ear clipping failed")
    tris.append([poly[j] for j in idx])
    return tris


def write_stl(path, name, tris):
    with open(path, "wb") as f:
        header = f"pwm-plan fixture {name} (mm)".encode()[:80]
        f.write(header.ljust(80, b" "))
        f.write(struct.pack("<I", len(tris)))
        for a, b, c in tris:
            u = [b[i] - a[i] for i in range(3)]
            v = [c[i] - a[i] for i in range(3)]
            nx, ny, nz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
            ln = math.sqrt(nx * nx + ny * ny + nz * nz) or 1.0
            f.write(struct.pack("<12fH", nx / ln, ny / ln, nz / ln, *a, *b, *c, 0))


# --------------------------------------------------------------------------- specimens


def polygon_specimen(pts, closed):
    """A wall along a polyline with sharp corners: (cells added to mesh), contour."""
    mesh = Mesh()
    mesh.band(pts, polygon_offsets(pts, closed), closed, WALL / 2)
    corners = pts if closed else pts[1:-1]
    return mesh, {"closed": closed, "corners": [list(p) for p in corners], "primitives": line_prims(pts, closed)}


def circle_contour(mesh, c, r):
    pts, nrm, err = arc_points(c, r, -90.0, 360.0)
    pts, nrm = pts[:-1], nrm[:-1]  # closed: drop the repeated start
    mesh.band(pts, nrm, True, WALL / 2)
    return {"closed": True, "corners": [], "primitives": [
        {"type": "arc", "centre": list(c), "radius": r, "start_deg": -90.0, "sweep_deg": 360.0}]}, err


def s_wall(c1, r):
    """Two half circles of radius r: the first over the top of c1 from its left (clockwise seen
    from +z), the second under c2 = c1 + (2r, 0) (counter-clockwise); tangent at the joint."""
    c2 = (c1[0] + 2 * r, c1[1])
    p1, n1, e1 = arc_points(c1, r, 180.0, -180.0)
    p2, n2, e2 = arc_points(c2, r, 180.0, 180.0)
    pts, nrm = p1 + p2[1:], n1 + n2[1:]
    mesh = Mesh()
    mesh.band(pts, nrm, False, WALL / 2)
    contour = {"closed": False, "corners": [], "primitives": [
        {"type": "arc", "centre": list(c1), "radius": r, "start_deg": 180.0, "sweep_deg": -180.0},
        {"type": "arc", "centre": list(c2), "radius": r, "start_deg": 180.0, "sweep_deg": 180.0}]}
    return mesh, [contour], max(e1, e2)


def rounded_rect(x0, y0, x1, y1, r):
    """Closed rounded rectangle (centreline corner radius r), counter-clockwise."""
    corners = [((x1 - r, y0 + r), -90.0), ((x1 - r, y1 - r), 0.0), ((x0 + r, y1 - r), 90.0), ((x0 + r, y0 + r), 180.0)]
    pts, nrm, prims, err = [], [], [], 0.0
    for k, (c, a0) in enumerate(corners):
        p, n, e = arc_points(c, r, a0, 90.0)
        err = max(err, e)
        pts += p
        nrm += n
        prims.append({"type": "arc", "centre": list(c), "radius": r, "start_deg": a0, "sweep_deg": 90.0})
        nc, na0 = corners[(k + 1) % 4]
        end = p[-1]
        start = (nc[0] + r * math.cos(math.radians(na0)), nc[1] + r * math.sin(math.radians(na0)))
        prims.append({"type": "line", "from": [end[0], end[1]], "to": [start[0], start[1]]})
    # consecutive arcs' end/start samples are joined by one straight cell each
    mesh = Mesh()
    mesh.band(pts, nrm, True, WALL / 2)
    # reorder so the contour starts at the first straight line's start (bottom side, left end)
    prims = prims[-1:] + prims[:-1]
    return mesh, [{"closed": True, "corners": [], "primitives": prims}], err


def ellipse(c, a, b, n=1000):
    pts, nrm = [], []
    for k in range(n):
        t = 2 * math.pi * k / n
        pts.append((c[0] + a * math.cos(t), c[1] + b * math.sin(t)))
        g = (b * math.cos(t), a * math.sin(t))  # outward normal direction
        ln = math.hypot(*g)
        nrm.append((-g[0] / ln, -g[1] / ln))  # left of CCW travel = inward
    # sagitta of the largest chord, where the curvature radius is a^2/b (the flat sides)
    step = max(math.dist(pts[k], pts[(k + 1) % n]) for k in range(n))
    err = step * step / (8 * a * a / b)
    mesh = Mesh()
    mesh.band(pts, nrm, True, WALL / 2)
    return mesh, [{"closed": True, "corners": [], "primitives": [
        {"type": "ellipse", "centre": list(c), "semi_axes": [a, b]}]}], err


def rect_partition(x0, y0, x1, y1, xp):
    """A closed rectangle and a partition from the bottom to the top side at x = xp, joined to
    both (two T-junctions: two rooms). The ring's long sides get samples at xp -+ WALL/2 so that
    the partition's cell shares their inner edges."""
    h = WALL / 2
    ring = [(x0, y0), (xp - h, y0), (xp + h, y0), (x1, y0), (x1, y1), (xp + h, y1), (xp - h, y1), (x0, y1)]
    mesh = Mesh()
    mesh.band(ring, polygon_offsets(ring, True), True, h)
    mesh.cells.append([(xp - h, y0 + h), (xp + h, y0 + h), (xp + h, y1 - h), (xp - h, y1 - h)])
    mesh.junctions = True
    mesh.lines.append(([(xp, y0), (xp, y1)], False))
    outer = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return mesh, [
        {"closed": True, "corners": [list(p) for p in outer], "primitives": line_prims(outer, True)},
        {"closed": False, "corners": [], "junctions": [[xp, y0], [xp, y1]],
         "primitives": [{"type": "line", "from": [xp, y0], "to": [xp, y1]}]},
    ]


SPECIMENS = {}


def specimen(name, description, layers=LAYERS):
    def deco(f):
        SPECIMENS[name] = (description, layers, f)
        return f
    return deco


@specimen("rect-wall", "rectangular wall, centreline 2100 x 450 mm, corners (100, 100) and (2200, 550): "
          "the paper specimen (examples/paper-specimen.svg)")
def _rect():
    mesh, c = polygon_specimen([(100, 100), (2200, 100), (2200, 550), (100, 550)], True)
    return mesh, [c], 0.0


@specimen("column", "round column, centreline diameter 600 mm, centre (500, 500)")
def _column():
    mesh = Mesh()
    c, err = circle_contour(mesh, (500, 500), 300)
    return mesh, [c], err


@specimen("column-small", "small round column, centreline diameter 120 mm, centre (300, 300): too small for the "
          "base to drive around")
def _column_small():
    mesh = Mesh()
    c, err = circle_contour(mesh, (300, 300), 60)
    return mesh, [c], err


@specimen("two-columns", "two round columns, centreline diameter 600 mm, centres (500, 500) and (3500, 500): 3 m apart")
def _two_columns():
    mesh = Mesh()
    c1, e1 = circle_contour(mesh, (500, 500), 300)
    c2, e2 = circle_contour(mesh, (3500, 500), 300)
    return mesh, [c1, c2], max(e1, e2)


@specimen("s-wall", "open S wall: two half circles of 1000 mm centreline radius, centres (1100, 1100) and "
          "(3100, 1100), from (100, 1100) to (4100, 1100)")
def _s_wall():
    return s_wall((1100, 1100), 1000)


@specimen("s-wall-tight", "open S wall: two half circles of 400 mm centreline radius, centres (500, 500) and "
          "(1300, 500), from (100, 500) to (1700, 500)")
def _s_tight():
    return s_wall((500, 500), 400)


@specimen("l-room", "L-shaped room, closed: centreline (100,100) (3100,100) (3100,1100) (1100,1100) (1100,2100) "
          "(100,2100): sides 3 m and 2 m, arms 1 m wide, one concave corner")
def _l_room():
    mesh, c = polygon_specimen([(100, 100), (3100, 100), (3100, 1100), (1100, 1100), (1100, 2100), (100, 2100)], True)
    return mesh, [c], 0.0


# 285 m of bead in 91 layers: 285000 / 91 / pi = 996.9 mm; 997 mm gives 285.03 m
COLUMN91_D = 997.0


@specimen("column-91", f"tall round column: centreline diameter {COLUMN91_D:g} mm, centre (600, 600), 91 layers "
          f"(910 mm): {91 * math.pi * COLUMN91_D / 1000:.2f} m of bead", layers=91)
def _column91():
    mesh = Mesh()
    c, err = circle_contour(mesh, (600, 600), COLUMN91_D / 2)
    return mesh, [c], err


@specimen("rect-partition", "rectangle 2100 x 1000 mm (centreline, corners (100, 100) and (2200, 1100)) with a "
          "partition at x = 1150 joined to both long sides: two rooms, two T-junctions")
def _partition():
    return (*[*rect_partition(100, 100, 2200, 1100, 1150)], 0.0)


@specimen("rect-inner-wall", "examples/two-wall.svg as a solid: rectangle 2100 x 250 mm (centreline, corners "
          "(100, 100) and (2200, 350)) and a free-standing inner wall from (400, 225) to (1900, 225)")
def _inner_wall():
    mesh, c1 = polygon_specimen([(100, 100), (2200, 100), (2200, 350), (100, 350)], True)
    m2, c2 = polygon_specimen([(400, 225), (1900, 225)], False)
    mesh.cells += m2.cells
    mesh.bands += m2.bands
    return mesh, [c1, c2], 0.0


@specimen("ellipse", "elliptic wall, centreline semi-axes 1000 x 500 mm, centre (1100, 600); 1000 samples")
def _ellipse():
    return ellipse((1100, 600), 1000, 500)


@specimen("rounded-rect", "rounded rectangle, centreline 2100 x 450 mm with 150 mm corner radii, corners of its "
          "bounding box (100, 100) and (2200, 550)")
def _rounded():
    return rounded_rect(100, 100, 2200, 550, 150)


@specimen("straight-wall", "open straight wall, centreline from (100, 100) to (2100, 100): 2 m")
def _straight():
    mesh, c = polygon_specimen([(100, 100), (2100, 100)], False)
    return mesh, [c], 0.0


def main():
    global WALL
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--out", default=os.path.join(here, "models"), help="output directory")
    ap.add_argument("--wall", type=float, default=WALL, help="wall thickness, mm")
    ap.add_argument("only", nargs="*", help="specimen names (default: all)")
    args = ap.parse_args()
    WALL = args.wall
    os.makedirs(args.out, exist_ok=True)
    design = {"units": "mm", "bead_width_mm": BEAD_WIDTH, "wall_thickness_mm": WALL,
              "generator": "make_models.py", "specimens": {}}
    for name, (desc, layers, f) in SPECIMENS.items():
        if args.only and name not in args.only:
            continue
        mesh, contours, err = f()
        for c in contours:
            c["length_mm"] = round(sum(prim_length(p) for p in c["primitives"]), 4)
        height = layers * LAYER_HEIGHT
        tris = mesh.triangles(height)
        write_stl(os.path.join(args.out, name + ".stl"), name, tris)
        variants = {"thin": f"models/{name}.stl"}
        solid = mesh.solid()
        if solid is not None:
            os.makedirs(os.path.join(args.out, "solid"), exist_ok=True)
            write_stl(os.path.join(args.out, "solid", name + ".stl"), name + " (solid footprint)", solid.triangles(height))
            variants["solid"] = f"models/solid/{name}.stl"
        if len(mesh.bands) > 1 and not mesh.junctions and name == "two-columns":
            # each column its own file, for Slic3r (see README.md: it loses what lies more than
            # about 2147 mm from the start of an object's extent)
            os.makedirs(os.path.join(args.out, "parts"), exist_ok=True)
            variants["parts"] = []
            for k, (pts, closed, left, right) in enumerate(mesh.bands, 1):
                part = Mesh()
                part.band(pts, [((l[0] - r[0]) / WALL, (l[1] - r[1]) / WALL) for l, r in zip(left, right)], closed, WALL / 2)
                write_stl(os.path.join(args.out, "parts", f"{name}.{k}.stl"), f"{name} part {k}", part.triangles(height))
                variants["parts"].append(f"models/parts/{name}.{k}.stl")
        if solid is None:  # an open wall or a junction: the ribbon, for Cura's surface mode
            os.makedirs(os.path.join(args.out, "ribbon"), exist_ok=True)
            write_stl(os.path.join(args.out, "ribbon", name + ".stl"), name + " (ribbon)", mesh.ribbon_triangles(height))
            variants["ribbon"] = f"models/ribbon/{name}.stl"
        design["specimens"][name] = {
            "stl": variants, "description": desc, "layers": layers,
            "layer_height_mm": LAYER_HEIGHT,
            "layer_z_mm": [round(LAYER_HEIGHT * (k + 1), 6) for k in range(layers)],
            "tessellation_error_mm": round(err, 6), "triangles": len(tris),
            "length_per_layer_mm": round(sum(c["length_mm"] for c in contours), 4),
            "contours": contours,
        }
        print(f"{name:16s} {len(tris):7d} triangles, {design['specimens'][name]['length_per_layer_mm']:9.1f} mm/layer",
              file=sys.stderr)
    with open(os.path.join(args.out, "design.json"), "w") as f:
        json.dump(design, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
