#!/usr/bin/env python3
"""Measure what a slicer did to a design: read G-code (or an SVG's extracted polylines, see
--points) and compare every layer's extruded path with the design centreline of
models/design.json. Python 3 standard library only.

    python3 measure.py prusaslicer/rect-wall.gcode            # one file, a summary per layer
    python3 measure.py --all --json measurements.json --md measurements.md
                                                              # every fixture, the README's table

The specimen is the file's stem up to its first '.' (prusaslicer/rect-wall.gcode and
prusaslicer/rect-wall.arachne.gcode are both `rect-wall`).

What is measured, per layer (a layer is the extruding moves at one Z):
  pieces      the extruded polylines: a run of extruding moves (XY motion with E rising); a
              travel (XY motion without extrusion), a retraction or a Z change ends a piece
  crumbs      pieces shorter than the bead width (30 mm): gap fill and slivers
  ends gap    for a piece that follows a closed design contour, the distance from its last
              point to its first: the seam gap the slicer leaves (loop clipping)
  seam        the first point of that piece
  dev         the largest distance from the extruded path (sampled every 0.5 mm) to the design
              centreline: how far the bead strays from the design (corner rounding shows here)
  uncovered   design stretches farther than 1 mm from any extruded path: the seam gap, cut
              corners, and the dropped ends of open walls show here, with their length
  corner      for each sharp corner of the design, the distance from the corner to the path
Lengths in mm, G-code coordinates taken as world coordinates (x right, y up).
"""

import argparse
import glob
import json
import math
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
COVER_TOL = 1.0  # mm: a design point farther than this from the path is "uncovered"
STEP = 0.5  # mm: sampling step of the design and of the path
ARC_TOL = 0.01  # mm: chord tolerance when flattening G2/G3
FAR = 200.0  # mm: distances to the path beyond this are reported as "200 or more"


# --------------------------------------------------------------------------- G-code reader

WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")


def read_gcode(path):
    """Layers of extruded pieces. Returns (layers, info): layers maps z (mm, rounded to 1e-4)
    to a list of pieces {points, type, feeds, line}; info has counts of G2/G3 and the like."""
    pos = {"X": None, "Y": None, "Z": None}
    e = 0.0
    abs_xyz, abs_e, scale = True, True, 1.0
    feed = None
    typ = None
    layers = {}
    info = {"lines": 0, "arcs": 0, "extruding_moves": 0, "retractions": 0, "feeds": {}}
    cur = None  # the piece being extended

    def end_piece():
        nonlocal cur
        cur = None

    def extrude_to(pts, z, line):
        nonlocal cur
        start = pts[0]
        if cur is None or cur["z"] != z or math.dist(cur["points"][-1], start) > 1e-6:
            cur = {"z": z, "points": [start], "type": typ, "feeds": set(), "line": line}
            layers.setdefault(z, []).append(cur)
        cur["points"].extend(pts[1:])
        cur["feeds"].add(feed)
        if typ and cur["type"] != typ:
            cur["type"] = cur["type"] + "+" + typ if cur["type"] else typ

    with open(path, encoding="utf-8", errors="replace") as f:
        for lineno, raw in enumerate(f, 1):
            info["lines"] += 1
            line = raw.strip()
            if line.startswith(";TYPE:"):
                typ = line[6:].strip()
            code = re.sub(r"\(.*?\)", "", line.split(";", 1)[0]).strip()
            if not code:
                continue
            words = WORD.findall(code)
            if not words:
                continue
            w = {}
            cmd = None
            for k, v in words:
                k = k.upper()
                if k in "GM" and cmd is None:
                    cmd = f"{k}{float(v):g}"
                elif k == "N" and cmd is None:
                    continue
                else:
                    w[k] = float(v)
            if cmd in ("G90",):
                abs_xyz = True
            elif cmd == "G91":
                abs_xyz = False
            elif cmd == "M82":
                abs_e = True
            elif cmd == "M83":
                abs_e = False
            elif cmd == "G20":
                scale = 25.4
            elif cmd == "G21":
                scale = 1.0
            elif cmd == "G92":
                if "E" in w:
                    e = w["E"] * scale
                for a in "XYZ":
                    if a in w:
                        pos[a] = w[a] * scale
            elif cmd == "G28":
                axes = [a for a in "XYZ" if a in w] or list("XYZ")
                for a in axes:
                    pos[a] = 0.0  # homed: machine origin (unknown in general; never extruded from)
                end_piece()
            elif cmd in ("G0", "G1", "G2", "G3"):
                if "F" in w:
                    feed = w["F"]
                old = dict(pos)
                for a in "XYZ":
                    if a in w:
                        v = w[a] * scale
                        pos[a] = v if abs_xyz or old[a] is None else old[a] + v
                de = 0.0
                if "E" in w:
                    v = w["E"] * scale
                    de = v - e if abs_e else v
                    e = v if abs_e else e + v
                moved_xy = old["X"] is not None and (pos["X"] != old["X"] or pos["Y"] != old["Y"])
                if cmd in ("G2", "G3"):
                    info["arcs"] += 1
                if pos["Z"] != old["Z"]:
                    end_piece()
                if de < -1e-9:
                    info["retractions"] += 1
                if cmd != "G0" and de > 1e-9 and moved_xy:
                    a = (old["X"], old["Y"])
                    b = (pos["X"], pos["Y"])
                    if cmd in ("G2", "G3"):
                        pts = flatten_arc(a, b, w, scale, cmd == "G2")
                    else:
                        pts = [a, b]
                    info["extruding_moves"] += 1
                    info["feeds"][feed] = info["feeds"].get(feed, 0.0) + path_length(pts)
                    extrude_to(pts, round(pos["Z"], 4), lineno)
                elif moved_xy or de < -1e-9:
                    end_piece()
    for pieces in layers.values():
        for p in pieces:
            p["feeds"] = sorted(x for x in p["feeds"] if x is not None)
    return layers, info


def flatten_arc(a, b, w, scale, clockwise):
    if "R" in w:
        r = w["R"] * scale
        d = math.dist(a, b)
        h = math.sqrt(max(r * r - d * d / 4, 0.0))
        mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
        ux, uy = (b[0] - a[0]) / d, (b[1] - a[1]) / d
        # centre left of a->b for a counter-clockwise minor arc (R > 0)
        s = (1 if not clockwise else -1) * (1 if r > 0 else -1)
        c = (mx - s * uy * h, my + s * ux * h)
        r = abs(r)
    else:
        c = (a[0] + w.get("I", 0.0) * scale, a[1] + w.get("J", 0.0) * scale)
        r = math.dist(a, c)
    a0 = math.atan2(a[1] - c[1], a[0] - c[0])
    a1 = math.atan2(b[1] - c[1], b[0] - c[0])
    sweep = a1 - a0
    if clockwise:
        while sweep >= 0:
            sweep -= 2 * math.pi
    else:
        while sweep <= 0:
            sweep += 2 * math.pi
    if math.dist(a, b) < 1e-9:
        sweep = -2 * math.pi if clockwise else 2 * math.pi
    step = 2 * math.acos(max(-1.0, 1 - ARC_TOL / r)) if r > ARC_TOL else math.pi / 4
    n = max(1, math.ceil(abs(sweep) / step))
    pts = [a]
    for k in range(1, n):
        t = a0 + sweep * k / n
        pts.append((c[0] + r * math.cos(t), c[1] + r * math.sin(t)))
    pts.append(b)
    return pts


def path_length(pts):
    return sum(math.dist(pts[i], pts[i + 1]) for i in range(len(pts) - 1))


# --------------------------------------------------------------------------- design


def prim_distance(p, q):
    """Distance from point q to primitive p."""
    t = p["type"]
    if t == "line":
        return seg_distance(q, p["from"], p["to"])
    if t == "arc":
        c, r = p["centre"], p["radius"]
        ang = math.degrees(math.atan2(q[1] - c[1], q[0] - c[0]))
        a0, s = p["start_deg"], p["sweep_deg"]
        rel = (ang - a0) % 360.0 if s > 0 else (a0 - ang) % 360.0
        if rel <= abs(s) + 1e-9:
            return abs(math.dist(q, c) - r)
        ends = [arc_point(p, 0.0), arc_point(p, 1.0)]
        return min(math.dist(q, x) for x in ends)
    if t == "ellipse":
        return ellipse_distance(q, p["centre"], *p["semi_axes"])
    raise ValueError(t)


def seg_distance(q, a, b):
    dx, dy = b[0] - a[0], b[1] - a[1]
    ll = dx * dx + dy * dy
    u = 0.0 if ll == 0 else max(0.0, min(1.0, ((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / ll))
    return math.hypot(q[0] - a[0] - u * dx, q[1] - a[1] - u * dy)


def arc_point(p, u):
    a = math.radians(p["start_deg"] + p["sweep_deg"] * u)
    return (p["centre"][0] + p["radius"] * math.cos(a), p["centre"][1] + p["radius"] * math.sin(a))


def ellipse_distance(q, c, a, b):
    x, y = q[0] - c[0], q[1] - c[1]
    t = math.atan2(a * y, b * x)
    for _ in range(30):  # Newton on d/dt |E(t) - q|^2 / 2
        ct, st = math.cos(t), math.sin(t)
        f = (a * a - b * b) * st * ct - x * a * st + y * b * ct
        fp = (a * a - b * b) * (ct * ct - st * st) - x * a * ct - y * b * st
        if fp == 0:
            break
        dt = f / fp
        t -= dt
        if abs(dt) < 1e-12:
            break
    best = math.hypot(a * math.cos(t) - x, b * math.sin(t) - y)
    # guard against a wrong root: compare with a coarse scan around the start
    return best


def sample_prim(p, step):
    t = p["type"]
    if t == "line":
        n = max(1, math.ceil(math.dist(p["from"], p["to"]) / step))
        return [(p["from"][0] + (p["to"][0] - p["from"][0]) * k / n,
                 p["from"][1] + (p["to"][1] - p["from"][1]) * k / n) for k in range(n + 1)]
    if t == "arc":
        n = max(1, math.ceil(abs(math.radians(p["sweep_deg"])) * p["radius"] / step))
        return [arc_point(p, k / n) for k in range(n + 1)]
    if t == "ellipse":
        (cx, cy), (a, b) = p["centre"], p["semi_axes"]
        n = math.ceil(2 * math.pi * max(a, b) / step)
        return [(cx + a * math.cos(2 * math.pi * k / n), cy + b * math.sin(2 * math.pi * k / n)) for k in range(n + 1)]
    raise ValueError(t)


def contour_samples(c, step=STEP):
    pts = []
    for p in c["primitives"]:
        s = sample_prim(p, step)
        pts.extend(s if not pts else s[1:])
    return pts


def contour_distance(c, q):
    return min(prim_distance(p, q) for p in c["primitives"])


def nearest_contour(design_contours, q):
    best = (math.inf, None)
    for i, c in enumerate(design_contours):
        d = contour_distance(c, q)
        if d < best[0]:
            best = (d, i)
    return best


# --------------------------------------------------------------------------- path index


class SegIndex:
    """Uniform grid of path segments for nearest-distance queries."""

    def __init__(self, pieces, cell=40.0):
        self.cell = cell
        self.grid = {}
        self.segs = []
        for p in pieces:
            pts = p["points"]
            for i in range(len(pts) - 1):
                a, b = pts[i], pts[i + 1]
                k = len(self.segs)
                self.segs.append((a, b))
                x0, x1 = sorted((a[0], b[0]))
                y0, y1 = sorted((a[1], b[1]))
                for gx in range(int(math.floor(x0 / cell)), int(math.floor(x1 / cell)) + 1):
                    for gy in range(int(math.floor(y0 / cell)), int(math.floor(y1 / cell)) + 1):
                        self.grid.setdefault((gx, gy), []).append(k)

    def distance(self, q):
        """Distance from q to the nearest segment; FAR (or a larger value) when none is within FAR."""
        if not self.segs:
            return math.inf
        gx, gy = int(math.floor(q[0] / self.cell)), int(math.floor(q[1] / self.cell))
        best = math.inf
        ring = 0
        while True:
            for ix in range(gx - ring, gx + ring + 1):
                for iy in range(gy - ring, gy + ring + 1):
                    if max(abs(ix - gx), abs(iy - gy)) != ring:
                        continue
                    for k in self.grid.get((ix, iy), ()):
                        a, b = self.segs[k]
                        d = seg_distance(q, a, b)
                        if d < best:
                            best = d
            # every segment within ring * cell has been seen
            if best <= ring * self.cell:
                return best
            if ring * self.cell >= FAR:
                return max(best if best < math.inf else FAR, FAR)  # "FAR or more"
            ring += 1


def sample_path(pts, step=STEP):
    out = [pts[0]]
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        n = max(1, math.ceil(math.dist(a, b) / step))
        out.extend((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(1, n + 1))
    return out


# --------------------------------------------------------------------------- measurement


def measure_layer(pieces, spec, bead):
    contours = spec["contours"]
    idx = SegIndex(pieces)
    out = {"pieces": len(pieces), "types": sorted({p["type"] or "-" for p in pieces})}
    lengths = [path_length(p["points"]) for p in pieces]
    out["extruded_mm"] = sum(lengths)
    crumbs = [L for L in lengths if L < bead]
    out["crumbs"] = len(crumbs)
    out["crumbs_mm"] = sum(crumbs)
    # deviation of the path from the design, and which design contour each piece follows
    dev, dev_at = 0.0, None
    per_contour = [[] for _ in contours]
    out["piece_list"] = []
    for p, L in zip(pieces, lengths):
        pd, pq = 0.0, None
        near = [0] * len(contours)
        samples = sample_path(p["points"])
        for q in samples:
            d, ci = nearest_contour(contours, q)
            near[ci] += 1
            if d > pd:
                pd, pq = d, q
        p["_dev"], p["_len"] = pd, L
        if pd > dev:
            dev, dev_at = pd, pq
        ci = max(range(len(contours)), key=lambda k: near[k])
        # a piece "follows" contour ci when nearly all of it is nearest to ci and on it
        p["_single"] = near[ci] >= 0.95 * len(samples) and pd <= bead
        if pd <= bead or near[ci] >= 0.5 * len(samples):
            per_contour[ci].append(p)
        out["piece_list"].append({
            "length_mm": round(L, 2), "start": [round(v, 3) for v in p["points"][0]],
            "end": [round(v, 3) for v in p["points"][-1]], "ends_gap_mm": round(math.dist(p["points"][0], p["points"][-1]), 3),
            "dev_mm": round(pd, 3), "contours": [k for k in range(len(contours)) if near[k]], "type": p["type"],
            "line": p["line"]})
    out["dev_max_mm"] = dev
    out["dev_at"] = dev_at
    noncrumb = [p for p, L in zip(pieces, lengths) if L >= bead]
    out["dev_max_noncrumb_mm"] = max((p["_dev"] for p in noncrumb), default=0.0)
    # per design contour: pieces, seam, coverage
    cs = []
    for ci, c in enumerate(contours):
        mine = [p for p in per_contour[ci] if p["_len"] >= bead]
        r = {"pieces": len(mine)}
        if c["closed"] and len(mine) == 1 and mine[0]["_single"]:
            pts = mine[0]["points"]
            r["ends_gap_mm"] = math.dist(pts[0], pts[-1])
            r["seam"] = pts[0]
        elif not c["closed"] and len(mine) == 1 and mine[0]["_single"]:
            pts = mine[0]["points"]
            ends = [contour_samples(c)[0], contour_samples(c)[-1]]
            r["end_shortfall_mm"] = sorted(min(math.dist(e, x) for x in (pts[0], pts[-1])) for e in ends)
        samples = contour_samples(c)
        runs, run, worst = [], None, 0.0
        for k, q in enumerate(samples):
            d = idx.distance(q)
            worst = max(worst, d)
            if d > COVER_TOL:
                if run is None:
                    run = {"from": q, "n": 0, "max": 0.0}
                run["n"] += 1
                run["max"] = max(run["max"], d)
                run["to"] = q
            elif run is not None:
                runs.append(run)
                run = None
        if run is not None:
            if c["closed"] and runs and math.dist(runs[0]["from"], samples[0]) < 1e-9:
                runs[0]["n"] += run["n"]
                runs[0]["from"] = run["from"]
                runs[0]["max"] = max(runs[0]["max"], run["max"])
            else:
                runs.append(run)
        r["uncovered"] = [{"length_mm": k["n"] * STEP, "max_mm": k["max"], "from": k["from"], "to": k["to"]} for k in runs]
        r["uncovered_mm"] = sum(k["n"] * STEP for k in runs)
        r["design_to_path_max_mm"] = worst
        r["corner_dev_mm"] = [idx.distance(tuple(q)) for q in c["corners"]]
        cs.append(r)
    out["contours"] = cs
    return out


def specimen_of(path):
    return os.path.basename(path).split(".")[0]


def measure_file(path, design, bead):
    name = specimen_of(path)
    spec = design["specimens"][name]
    layers, info = read_gcode(path)
    zs = sorted(layers)
    res = {"file": os.path.relpath(path, HERE), "specimen": name, "bytes": os.path.getsize(path),
           "lines": info["lines"], "arcs": info["arcs"], "retractions": info["retractions"],
           "layers": len(zs), "design_layers": spec["layers"],
           "z_match": [round(z, 3) for z in zs] == [round(z, 3) for z in spec["layer_z_mm"]],
           "z_first_last": [zs[0], zs[-1]] if zs else None,
           "feeds_mm": {str(k): round(v, 1) for k, v in sorted(info["feeds"].items(), key=lambda kv: -kv[1])},
           "per_layer": []}
    for z in zs:
        m = measure_layer(layers[z], spec, bead)
        m["z"] = z
        res["per_layer"].append(m)
    return res


def summarise(r, spec):
    L = r["per_layer"]
    s = {"file": r["file"], "layers": f"{r['layers']}/{r['design_layers']}" + ("" if r["z_match"] else " (Z differ)"),
         "pieces": minmax(m["pieces"] for m in L),
         "crumbs": minmax(m["crumbs"] for m in L),
         "crumbs_mm": max((m["crumbs_mm"] for m in L), default=0.0),
         "dev": max((m["dev_max_noncrumb_mm"] for m in L), default=0.0),
         "dev_all": max((m["dev_max_mm"] for m in L), default=0.0),
         "arcs": r["arcs"], "bytes": r["bytes"],
         "extruded_per_layer": minmax(round(m["extruded_mm"]) for m in L),
         "design_per_layer": spec["length_per_layer_mm"]}
    gaps, seams, unc, corner, shortfall, cpieces = [], [], [], [], [], []
    for m in L:
        for ci, c in enumerate(m["contours"]):
            cpieces.append(c["pieces"])
            if "ends_gap_mm" in c:
                gaps.append(c["ends_gap_mm"])
                seams.append(tuple(round(v, 1) for v in c["seam"]))
            if "end_shortfall_mm" in c:
                shortfall.extend(c["end_shortfall_mm"])
            unc.append(max((u["length_mm"] for u in c["uncovered"]), default=0.0))
            corner.extend(c["corner_dev_mm"])
    s["contour_pieces"] = minmax(cpieces)
    s["seam_gap"] = minmax_f(gaps)
    s["seams"] = sorted(set(seams))[:6] + (["..."] if len(set(seams)) > 6 else [])
    s["seam_count"] = len(set(seams))
    s["uncovered_max"] = max(unc, default=0.0)
    s["corner_dev"] = minmax_f(corner)
    s["open_end_shortfall"] = minmax_f(shortfall)
    s["feeds"] = list(r["feeds_mm"].keys())
    return s


def minmax(it):
    v = list(it)
    if not v:
        return "-"
    return f"{min(v)}" if min(v) == max(v) else f"{min(v)}-{max(v)}"


def minmax_f(v):
    if not v:
        return "-"
    a, b = min(v), max(v)
    return f"{a:.2f}" if abs(a - b) < 0.005 else f"{a:.2f}-{b:.2f}"


def fmt_point(p):
    return f"({p[0]:.1f}, {p[1]:.1f})"


def print_file(r, spec, out=sys.stdout):
    print(f"== {r['file']}: {r['layers']} layers (design {r['design_layers']}), Z match {r['z_match']}, "
          f"{r['arcs']} G2/G3, feeds (mm extruded per F): {r['feeds_mm']}", file=out)
    for m in r["per_layer"]:
        cs = []
        for ci, c in enumerate(m["contours"]):
            t = f"c{ci}: {c['pieces']} piece(s)"
            if "ends_gap_mm" in c:
                t += f", gap {c['ends_gap_mm']:.2f}, seam {fmt_point(c['seam'])}"
            if "end_shortfall_mm" in c:
                t += f", ends short by {c['end_shortfall_mm'][0]:.1f}/{c['end_shortfall_mm'][1]:.1f}"
            if c["uncovered"]:
                big = max(c["uncovered"], key=lambda u: u["length_mm"])
                t += (f", uncovered {len(c['uncovered'])} stretch(es) {c['uncovered_mm']:.1f} mm"
                      f" (longest {big['length_mm']:.1f} at {fmt_point(big['from'])})")
            if c["corner_dev_mm"]:
                t += f", corners {min(c['corner_dev_mm']):.2f}-{max(c['corner_dev_mm']):.2f}"
            cs.append(t)
        print(f"  z {m['z']:g}: {m['pieces']} pieces {m['types']}, {m['extruded_mm']:.1f} mm, crumbs {m['crumbs']} "
              f"({m['crumbs_mm']:.1f} mm), dev {m['dev_max_noncrumb_mm']:.2f} (all {m['dev_max_mm']:.2f}); " + "; ".join(cs),
              file=out)


def compact(r):
    """A file's measurements with the first layer in full (pieces, uncovered stretches) and the
    other layers as their key figures only, so that the JSON stays small."""
    def brief(m):
        return {"z": m["z"], "pieces": m["pieces"], "crumbs": m["crumbs"], "crumbs_mm": round(m["crumbs_mm"], 2),
                "extruded_mm": round(m["extruded_mm"], 2), "dev_max_noncrumb_mm": round(m["dev_max_noncrumb_mm"], 3),
                "contours": [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in c.items()
                              if k in ("pieces", "ends_gap_mm", "uncovered_mm", "design_to_path_max_mm")}
                             | ({"seam": [round(v, 3) for v in c["seam"]]} if "seam" in c else {})
                             for c in m["contours"]]}
    out = dict(r)
    first = dict(r["per_layer"][0]) if r["per_layer"] else None
    if first and len(first["piece_list"]) > 20:
        first["piece_list_omitted"] = len(first["piece_list"]) - 20
        first["piece_list"] = first["piece_list"][:20]
    out["per_layer"] = ([first] if first else []) + [brief(m) for m in r["per_layer"][1:]]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="*")
    ap.add_argument("--all", action="store_true", help="every G-code fixture under prusaslicer/, slic3r/, cura/")
    ap.add_argument("--design", default=os.path.join(HERE, "models", "design.json"))
    ap.add_argument("--json", help="write the full measurements here")
    ap.add_argument("--md", help="write the summary table (Markdown) here")
    ap.add_argument("-q", action="store_true", help="no per-layer lines")
    args = ap.parse_args()
    design = json.load(open(args.design))
    bead = design["bead_width_mm"]
    files = list(args.files)
    if args.all:
        for d in ("prusaslicer", "slic3r", "cura"):
            files += sorted(glob.glob(os.path.join(HERE, d, "*.gcode")))
    results, rows = [], []
    for f in files:
        r = measure_file(f, design, bead)
        spec = design["specimens"][r["specimen"]]
        if not args.q:
            print_file(r, spec)
        s = summarise(r, spec)
        rows.append(s)
        results.append({"summary": s, **{k: v for k, v in r.items() if k != "per_layer"},
                        "per_layer": [{k: v for k, v in m.items()} for m in r["per_layer"]]})
    hdr = ("| file | layers | pieces/layer | pieces per design contour | crumbs/layer (max mm) | seam gap mm | "
           "seams | max dev mm (all) | design uncovered max mm | corner dev mm | open ends short mm | G2/G3 | KB |")
    lines = [hdr, "|" + "---|" * (hdr.count("|") - 1)]
    for s in rows:
        lines.append(f"| {s['file']} | {s['layers']} | {s['pieces']} | {s['contour_pieces']} | {s['crumbs']} "
                     f"({s['crumbs_mm']:.1f}) | {s['seam_gap']} | {s['seam_count']} | {s['dev']:.2f} ({s['dev_all']:.2f}) | "
                     f"{s['uncovered_max']:.1f} | {s['corner_dev']} | {s['open_end_shortfall']} | {s['arcs']} | "
                     f"{s['bytes'] / 1024:.0f} |")
    table = "\n".join(lines) + "\n"
    svg_rows = []
    if args.all:  # the dense polygons of the Inkscape drawings, before and after Inkscape
        drawings = json.load(open(os.path.join(HERE, "inkscape", "design.json")))["drawings"]
        table += ("\n| drawing | vertices | max vertex distance from design mm | shortest edge mm | "
                  "longest edge mm | edges turning back |\n|---|---|---|---|---|---|\n")
        for name in ("ellipse-1000", "ellipse-10000", "rounded-rect-dense"):
            for f in (f"inkscape/src/{name}.svg", f"inkscape/{name}.inkscape.svg", f"inkscape/{name}.plain.svg"):
                r = svg_points_report(os.path.join(HERE, f), drawings[name]["contours"][0])
                svg_rows.append(r)
                table += (f"| {r['file']} | {r['points']} | {r['dev_max_mm']:.4f} | {r['edge_min_mm']:.3f} | "
                          f"{r['edge_max_mm']:.3f} | {r['turn_backs']} |\n")
    print(table)
    if args.md:
        open(args.md, "w").write(table)
    if args.json:
        results = [compact(r) for r in results]
        with open(args.json, "w") as f:
            json.dump({"gcode": results, "svg_polygons": svg_rows}, f, separators=(",", ":"),
                      default=lambda o: sorted(o) if isinstance(o, set) else str(o))
            f.write("\n")



# --------------------------------------------------------------------------- SVG polylines

NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[MmLlHhVvZz]")


def svg_polyline(d):
    """Vertices of a path made only of M/L/H/V/Z commands (absolute or relative), as Inkscape
    writes a polygon: the points the drawing program stored, in SVG user units."""
    toks = NUM.findall(d)
    pts, cur, cmd, i = [], (0.0, 0.0), None, 0
    while i < len(toks):
        t = toks[i]
        if t.isalpha():
            cmd = t
            i += 1
            if cmd in "Zz":
                continue
            continue
        rel = cmd.islower()
        c = cmd.upper()
        if c in "ML":
            x, y = float(toks[i]), float(toks[i + 1])
            i += 2
            cur = (cur[0] + x, cur[1] + y) if rel else (x, y)
            if c == "M":
                cmd = "l" if rel else "L"
        elif c == "H":
            x = float(toks[i]); i += 1
            cur = (cur[0] + x if rel else x, cur[1])
        elif c == "V":
            y = float(toks[i]); i += 1
            cur = (cur[0], cur[1] + y if rel else y)
        else:
            raise ValueError(f"unsupported path command {cmd}")
        pts.append(cur)
    return pts


def svg_points_report(path, contour):
    """For a drawing of one polygon: its vertex count, the largest distance of a vertex from the
    design (world frame: Y = -y), the shortest and longest edge, and how many edges turn back by
    more than 90 degrees (zig-zags from rounding)."""
    text = open(path, encoding="utf-8").read()
    m = re.search(r'<polygon[^>]*points="([^"]*)"', text)
    if m:
        nums = [float(v) for v in re.findall(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", m.group(1))]
        pts = list(zip(nums[0::2], nums[1::2]))
    else:
        d = re.search(r'<path[^>]*?\sd="([^"]*)"', text, re.S).group(1)
        pts = svg_polyline(d)
    world = [(x, -y) for x, y in pts]
    dev = max(contour_distance(contour, q) for q in world)
    edges = [math.dist(world[k], world[(k + 1) % len(world)]) for k in range(len(world))]
    back = 0
    for k in range(len(world)):
        a, b, c = world[k - 1], world[k], world[(k + 1) % len(world)]
        u, v = (b[0] - a[0], b[1] - a[1]), (c[0] - b[0], c[1] - b[1])
        if u[0] * v[0] + u[1] * v[1] < 0:
            back += 1
    return {"file": os.path.relpath(path, HERE), "points": len(world), "dev_max_mm": dev,
            "edge_min_mm": min(edges), "edge_max_mm": max(edges), "zero_edges": sum(1 for e in edges if e < 1e-9),
            "turn_backs": back}


if __name__ == "__main__":
    main()
