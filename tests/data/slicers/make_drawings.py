#!/usr/bin/env python3
"""Write the hand-written SVG sources of the Inkscape fixtures (inkscape/src/*.svg) and their
design centrelines (inkscape/design.json). Python 3 standard library only.

    python3 tests/data/slicers/make_drawings.py

make_fixtures.sh then opens every source in Inkscape, converts objects to paths (and, for the
drawings that say so, moves or rotates them with Inkscape's own transform actions) and saves
each twice: as Inkscape SVG (inkscape/NAME.inkscape.svg) and as plain SVG
(inkscape/NAME.plain.svg).

Every drawing is of the wall's centreline, one user unit = 1 mm (viewBox in mm), the stroke
only suggests the bead. The design centrelines are given in pwm-plan's world frame for SVG
(src/specimen/mod.rs, "Frame"): world X = SVG x, world Y = -SVG y, in mm, origin at the
viewBox origin (0, 0 here), after every transform; the format is that of models/design.json.
Print them with `--layers 10` (10 mm layers, the robot file's default height).
"""

import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "inkscape")

INK_NS = ('xmlns="http://www.w3.org/2000/svg" '
          'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
          'xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd"')
STROKE = 'fill="none" stroke="black" stroke-width="30"'


def svg(w, h, title, desc, body):
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<svg {INK_NS} width="{w}mm" height="{h}mm" viewBox="0 0 {w} {h}">\n'
            f'  <title>{title}</title>\n  <desc>{desc}</desc>\n{body}</svg>\n')


def layer(label, transform, inner):
    t = f' transform="{transform}"' if transform else ""
    return f'  <g inkscape:groupmode="layer" id="layer-{label.lower()}" inkscape:label="{label}"{t}>\n{inner}  </g>\n'


def pts3(points):
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in points)


def w(p):
    """SVG (x, y) to world (X, Y) mm."""
    return [p[0], -p[1]]


def line(a, b):
    return {"type": "line", "from": w(a), "to": w(b)}


def arc_world(c, r, start_deg_svg, sweep_deg_svg):
    """An arc given in SVG angles (y down, positive = clockwise on screen) in world terms:
    the angle and the sweep change sign."""
    return {"type": "arc", "centre": w(c), "radius": r, "start_deg": -start_deg_svg, "sweep_deg": -sweep_deg_svg}


def closed_poly(pts):
    return {"closed": True, "corners": [w(p) for p in pts],
            "primitives": [line(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]}


def ellipse_points(cx, cy, a, b, n):
    return [(cx + a * math.cos(2 * math.pi * k / n), cy + b * math.sin(2 * math.pi * k / n)) for k in range(n)]


def rounded_rect_points(x0, y0, x1, y1, r, step):
    """A rounded rectangle (SVG coordinates) sampled about every `step` mm along its length."""
    pts = []
    corners = [((x1 - r, y0 + r), -90), ((x1 - r, y1 - r), 0), ((x0 + r, y1 - r), 90), ((x0 + r, y0 + r), 180)]
    for k, (c, a0) in enumerate(corners):
        n = max(2, math.ceil(math.pi / 2 * r / step))
        for i in range(n):
            a = math.radians(a0 + 90 * i / n)
            pts.append((c[0] + r * math.cos(a), c[1] + r * math.sin(a)))
        # the straight side to the next corner's start
        nc, na = corners[(k + 1) % 4]
        p = (c[0] + r * math.cos(math.radians(a0 + 90)), c[1] + r * math.sin(math.radians(a0 + 90)))
        q = (nc[0] + r * math.cos(math.radians(na)), nc[1] + r * math.sin(math.radians(na)))
        m = max(1, math.ceil(math.dist(p, q) / step))
        for i in range(m):
            pts.append((p[0] + (q[0] - p[0]) * i / m, p[1] + (q[1] - p[1]) * i / m))
    return pts


def rounded_rect_design(x0, y0, x1, y1, r):
    prims = []
    corners = [((x1 - r, y0 + r), -90), ((x1 - r, y1 - r), 0), ((x0 + r, y1 - r), 90), ((x0 + r, y0 + r), 180)]
    for k, (c, a0) in enumerate(corners):
        prims.append(arc_world(c, r, a0, 90))
        nc, na = corners[(k + 1) % 4]
        p = (c[0] + r * math.cos(math.radians(a0 + 90)), c[1] + r * math.sin(math.radians(a0 + 90)))
        q = (nc[0] + r * math.cos(math.radians(na)), nc[1] + r * math.sin(math.radians(na)))
        prims.append(line(p, q))
    return {"closed": True, "corners": [], "primitives": prims}


DRAWINGS = {}


def drawing(name, actions="select-all;object-to-path"):
    def deco(f):
        DRAWINGS[name] = (actions, f)
        return f
    return deco


@drawing("rect-wall")
def _rect():
    desc = ("The paper specimen: a rectangular wall whose centreline is 2100 x 450 mm with corners at (100, 100) "
            "and (2200, 550) mm, drawn as a rect at (50, 75) in a layer translated by (50, 25).")
    body = layer("Wall", "translate(50,25)", f'    <rect id="wall" x="50" y="75" width="2100" height="450" {STROKE}/>\n')
    c = closed_poly([(100, 100), (2200, 100), (2200, 550), (100, 550)])
    return svg(2300, 650, "Rectangular wall 2100 x 450 mm", desc, body), [c]


@drawing("column")
def _column():
    desc = "A round column: centreline circle of 600 mm diameter centred at (400, 400) mm."
    body = layer("Column", None, f'    <circle id="column" cx="400" cy="400" r="300" {STROKE}/>\n')
    return svg(800, 800, "Round column, 600 mm", desc, body), [
        {"closed": True, "corners": [], "primitives": [arc_world((400, 400), 300, 0, 360)]}]


@drawing("two-columns")
def _two():
    desc = "Two round columns of 600 mm centreline diameter, centres (400, 400) and (3400, 400) mm: 3 m apart."
    body = layer("Columns", None, f'    <circle id="column-1" cx="400" cy="400" r="300" {STROKE}/>\n'
                                  f'    <circle id="column-2" cx="3400" cy="400" r="300" {STROKE}/>\n')
    return svg(3800, 800, "Two round columns 3 m apart", desc, body), [
        {"closed": True, "corners": [], "primitives": [arc_world((400, 400), 300, 0, 360)]},
        {"closed": True, "corners": [], "primitives": [arc_world((3400, 400), 300, 0, 360)]}]


@drawing("s-wall")
def _s():
    desc = ("An open S wall: two half circles of 1000 mm centreline radius, from (100, 1100) over (1100, 100) to "
            "(2100, 1100), then under (3100, 2100) to (4100, 1100) mm, drawn as two SVG arcs.")
    body = layer("Wall", None, f'    <path id="s-wall" d="M 100,1100 A 1000,1000 0 0 1 2100,1100 '
                               f'A 1000,1000 0 0 0 4100,1100" {STROKE}/>\n')
    c = {"closed": False, "corners": [], "primitives": [arc_world((1100, 1100), 1000, 180, 180),
                                                         arc_world((3100, 1100), 1000, 180, -180)]}
    return svg(4200, 2200, "Open S wall, two 1 m half circles", desc, body), [c]


@drawing("l-room", actions="select-all;object-to-path;transform-rotate:90")
def _l():
    # Drawn lying on its side; Inkscape rotates it by 90 degrees (clockwise on screen) about the
    # centre of its bounding box, and writes the result into the path (its default "optimised"
    # transform storage). Bounding box of the centreline: x 600..2600, y 100..3100 (the stroke
    # adds 15 mm each side but is symmetric, so the centre is the same): centre (1600, 1600).
    src = [(600, 100), (1600, 100), (1600, 1100), (2600, 1100), (2600, 3100), (600, 3100)]
    cx, cy = 1600, 1600

    def rot(p):  # 90 degrees clockwise on screen (SVG's positive angle), about (cx, cy)
        x, y = p[0] - cx, p[1] - cy
        return (cx - y, cy + x)

    desc = ("An L-shaped room, closed: drawn lying on its side as a path with relative commands, then rotated by "
            "90 degrees by Inkscape (transform-rotate). Sides 3 m and 2 m, arms 1 m wide, one concave corner.")
    d = "m 600,100 h 1000 v 1000 h 1000 v 2000 h -2000 z"
    body = layer("Room", None, f'    <path id="room" d="{d}" {STROKE}/>\n')
    return svg(3200, 3200, "L-shaped room", desc, body), [closed_poly([rot(p) for p in src])]


@drawing("ellipse")
def _ellipse():
    desc = "An elliptic wall: centreline semi-axes 1000 x 500 mm centred at (1100, 600) mm, as an SVG ellipse."
    body = layer("Wall", None, f'    <ellipse id="wall" cx="1100" cy="600" rx="1000" ry="500" {STROKE}/>\n')
    return svg(2200, 1200, "Elliptic wall (ellipse element)", desc, body), [
        {"closed": True, "corners": [], "primitives": [{"type": "ellipse", "centre": [1100, -600], "semi_axes": [1000, 500]}]}]


def _ellipse_polygon(n):
    desc = (f"The same elliptic wall (semi-axes 1000 x 500 mm, centre (1100, 600) mm) as a polygon of {n} points "
            f"written to three decimals.")
    body = layer("Wall", None, f'    <polygon id="wall" points="{pts3(ellipse_points(1100, 600, 1000, 500, n))}" {STROKE}/>\n')
    return svg(2200, 1200, f"Elliptic wall, {n}-point polygon", desc, body), [
        {"closed": True, "corners": [], "primitives": [{"type": "ellipse", "centre": [1100, -600], "semi_axes": [1000, 500]}]}]


@drawing("ellipse-1000")
def _e1000():
    return _ellipse_polygon(1000)


@drawing("ellipse-10000")
def _e10000():
    return _ellipse_polygon(10000)


@drawing("rounded-rect")
def _rr():
    desc = ("A rounded rectangle: centreline 2100 x 450 mm with 150 mm corner radii, bounding box (100, 100) to "
            "(2200, 550) mm, as an SVG rect with rx.")
    body = layer("Wall", None, f'    <rect id="wall" x="100" y="100" width="2100" height="450" rx="150" {STROKE}/>\n')
    return svg(2300, 650, "Rounded rectangle (rect with rx)", desc, body), [rounded_rect_design(100, 100, 2200, 550, 150)]


@drawing("rounded-rect-dense")
def _rrd():
    pts = rounded_rect_points(100, 100, 2200, 550, 150, 1.0)
    desc = (f"The same rounded rectangle sampled every 1 mm along its centreline ({len(pts)} points, corners and "
            f"sides alike) and written to three decimals, as a CAD export or a script would.")
    body = layer("Wall", None, f'    <polygon id="wall" points="{pts3(pts)}" {STROKE}/>\n')
    return svg(2300, 650, "Rounded rectangle, densely sampled", desc, body), [rounded_rect_design(100, 100, 2200, 550, 150)]


# transform-translate takes px (1/96 in), not the document's mm: 377.95276 px = 100.0000003 mm
@drawing("two-wall-moved", actions="select-all;object-to-path;transform-translate:377.95276,188.97638")
def _two_wall():
    desc = ("examples/two-wall.svg redrawn: an outer rectangle 2100 x 250 mm and a free-standing inner wall, drawn "
            "50 mm higher and 100 mm further left, then moved by Inkscape (transform-translate by 100 mm, 50 mm): outer "
            "corners (100, 100) and (2200, 350), inner wall (400, 225) to (1900, 225) mm.")
    body = layer("Walls", None, f'    <rect id="outer" x="0" y="50" width="2100" height="250" {STROKE}/>\n'
                                f'    <line id="partition" x1="300" y1="175" x2="1800" y2="175" {STROKE}/>\n')
    return svg(2300, 450, "Outer wall and inner wall", desc, body), [
        closed_poly([(100, 100), (2200, 100), (2200, 350), (100, 350)]),
        {"closed": False, "corners": [], "primitives": [line((400, 225), (1900, 225))]}]


def main():
    os.makedirs(os.path.join(OUT, "src"), exist_ok=True)
    design = {"units": "mm", "frame": "pwm-plan SVG world frame: X = SVG x, Y = -SVG y, viewBox origin (0, 0)",
              "layers": 10, "layer_height_mm": 10, "layer_z_mm": [10.0 * (k + 1) for k in range(10)],
              "generator": "make_drawings.py", "drawings": {}}
    for name, (actions, f) in DRAWINGS.items():
        text, contours = f()
        with open(os.path.join(OUT, "src", name + ".svg"), "w") as fh:
            fh.write(text)
        for c in contours:
            c["length_mm"] = round(sum(prim_len(p) for p in c["primitives"]), 4)
        design["drawings"][name] = {"source": f"inkscape/src/{name}.svg", "inkscape_actions": actions,
                                    "outputs": [f"inkscape/{name}.inkscape.svg", f"inkscape/{name}.plain.svg"],
                                    "layers": 10, "layer_height_mm": 10,
                                    "layer_z_mm": [10.0 * (k + 1) for k in range(10)],
                                    "length_per_layer_mm": round(sum(c["length_mm"] for c in contours), 4),
                                    "contours": contours}
    with open(os.path.join(OUT, "design.json"), "w") as fh:
        json.dump(design, fh, indent=1)
        fh.write("\n")


def prim_len(p):
    if p["type"] == "line":
        return math.dist(p["from"], p["to"])
    if p["type"] == "arc":
        return abs(math.radians(p["sweep_deg"])) * p["radius"]
    a, b = p["semi_axes"]
    n = 200000
    return sum(math.dist((a * math.cos(2 * math.pi * k / n), b * math.sin(2 * math.pi * k / n)),
                         (a * math.cos(2 * math.pi * (k + 1) / n), b * math.sin(2 * math.pi * (k + 1) / n)))
               for k in range(n))


if __name__ == "__main__":
    main()
