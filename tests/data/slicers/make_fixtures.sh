#!/bin/sh
# Regenerate every fixture in this directory: the models, the three slicers' G-code and the
# Inkscape drawings. CI does not run this (the outputs are committed); it records exactly how
# they were made. Needs python3, perl, prusa-slicer 2.5, slic3r 1.3, CuraEngine 4.13 and
# inkscape 1.2 (Debian 12 packages prusa-slicer, slic3r, cura-engine, inkscape).
#
#   sh tests/data/slicers/make_fixtures.sh
#
# Outputs differ from the committed ones only in the slicers' time stamps.
set -eu
cd "$(dirname "$0")"

PRUSA_DATADIR=$(mktemp -d /tmp/pwm-plan-prusa.XXXXXX)   # keep PrusaSlicer out of ~/.config
INKSCAPE_HOME=$(mktemp -d /tmp/pwm-plan-inkscape.XXXXXX) # and Inkscape (a fresh default profile)
trap 'rm -rf "$PRUSA_DATADIR" "$INKSCAPE_HOME"' EXIT

python3 make_models.py
python3 make_drawings.py

THIN="rect-wall column two-columns s-wall s-wall-tight l-room column-91 rect-partition rect-inner-wall ellipse rounded-rect straight-wall"

# ---------------------------------------------------------------- PrusaSlicer 2.5 (Arachne, its default)
prusa() { # MODEL OUT [options]
    m=$1; o=$2; shift 2
    prusa-slicer --datadir "$PRUSA_DATADIR" --load configs/prusaslicer.ini "$@" \
        --export-gcode --dont-arrange "$m" -o "$o" >/dev/null 2>&1
}
# Arachne prints nothing for the L-shaped room ("The print is empty": see README.md)
for n in $THIN; do
    [ "$n" = l-room ] && continue
    prusa "models/$n.stl" "prusaslicer/$n.gcode"
done
# a column the base cannot drive around: it stands still (PrusaSlicer alone)
prusa models/column-small.stl prusaslicer/column-small.gcode
# the classic perimeter generator (PrusaSlicer <= 2.4, and 2.5's other choice)
for n in rect-wall l-room; do
    prusa "models/$n.stl" "prusaslicer/$n.classic.gcode" --perimeter-generator classic
done

# ---------------------------------------------------------------- Slic3r 1.3
# 10 mm layers need a layer height range (see slic3r-layers.pl); the plain CLI prints 1 mm layers.
for n in $THIN; do perl slic3r-layers.pl 10 "slic3r/$n.gcode" configs/slic3r.ini "models/$n.stl" >/dev/null; done
# the two columns as two objects (two files), which Slic3r slices separately
perl slic3r-layers.pl 10 slic3r/two-columns.two-objects.gcode configs/slic3r.ini models/parts/two-columns.1.stl models/parts/two-columns.2.stl >/dev/null
slic3r --load configs/slic3r.ini --dont-arrange models/column.stl -o slic3r/column.cli-1mm-layers.gcode >/dev/null

# ---------------------------------------------------------------- CuraEngine 4.13
cura() { # MODEL OUT [-s key=value ...]
    m=$1; o=$2; shift 2
    CuraEngine slice -j configs/cura/pwm-plan-concrete.def.json "$@" -l "$m" -o "$o" >/dev/null 2>&1
}
# closed specimens: the solid footprint (one wall, inset half a bead, is the centreline)
for n in rect-wall column two-columns l-room column-91 ellipse rounded-rect; do
    cura "models/solid/$n.stl" "cura/$n.gcode"
done
# open walls: the zero-thickness ribbon in surface mode
for n in s-wall s-wall-tight; do
    cura "models/ribbon/$n.stl" "cura/$n.gcode" -s magic_mesh_surface_mode=surface
done
# what Cura does with the thin-wall models that PrusaSlicer and Slic3r print as one bead
for n in rect-wall column; do cura "models/$n.stl" "cura/$n.thin.gcode"; done
for n in rect-wall straight-wall rect-partition; do
    cura "models/$n.stl" "cura/$n.thin-walls.gcode" -s fill_outline_gaps=true
done
for n in straight-wall rect-partition; do
    cura "models/ribbon/$n.stl" "cura/$n.ribbon.gcode" -s magic_mesh_surface_mode=surface
done

# ---------------------------------------------------------------- Inkscape 1.2
for src in inkscape/src/*.svg; do
    n=$(basename "$src" .svg)
    actions=$(python3 -c "import json,sys; print(json.load(open('inkscape/design.json'))['drawings'][sys.argv[1]]['inkscape_actions'])" "$n")
    XDG_CONFIG_HOME="$INKSCAPE_HOME/config" XDG_DATA_HOME="$INKSCAPE_HOME/data" XDG_CACHE_HOME="$INKSCAPE_HOME/cache" \
        inkscape --actions="$actions;export-filename:inkscape/$n.inkscape.svg;export-do" "$src" >/dev/null 2>&1
    XDG_CONFIG_HOME="$INKSCAPE_HOME/config" XDG_DATA_HOME="$INKSCAPE_HOME/data" XDG_CACHE_HOME="$INKSCAPE_HOME/cache" \
        inkscape --actions="$actions;export-filename:inkscape/$n.plain.svg;export-plain-svg;export-do" "$src" >/dev/null 2>&1
done
echo "done"
