#!/usr/bin/env bash
# Regenerate the shipped test dumps in tests/data/ from the LIGGGHTS inputs in this folder.
# Needs the Debian `liggghts` (3.8.0) on PATH.  Usage: bash tests/data/inputs/make_testdata.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$(dirname "$here")"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
for case in spheres rods insert; do
    mkdir -p "$work/$case"
    cp "$here/$case.in" "$work/$case/"
    (cd "$work/$case" && liggghts -in "$case.in" -screen run.screen -log log.liggghts)
done
s="$work/spheres"
cp "$s/dump.spheres" "$data/dump.spheres"
gzip -9 -n -c "$s/dump.spheres" > "$data/dump.spheres.gz"
rm -rf "$data/spheres_frames" "$data/spheres_vtk"
mkdir -p "$data/spheres_frames" "$data/spheres_vtk"
cp "$s"/dump.spheres_*.txt "$data/spheres_frames/"
# two VTK frames of each flavour, with the bounding-box files LIGGGHTS writes beside them
for ts in 20000 24000; do
    cp "$s/spheres_$ts.vtk" "$s/spheres_$ts.vtu" "$s/spheres_boundingBox_$ts.vtk" \
       "$s/spheres_boundingBox_$ts.vtr" "$data/spheres_vtk/"
done
cp "$s/spheres_24000.vtp" "$data/spheres_vtk/"  # XML PolyData (its box is the .vtr above)
# a run killed while writing: the first 3 frames and half of the 4th, cut mid-line
python3 - "$s/dump.spheres" "$data/dump.spheres_truncated" <<'PY'
import sys
text = open(sys.argv[1], "rb").read()
starts = [i for i in range(len(text)) if text.startswith(b"ITEM: TIMESTEP", i)]
cut = (starts[3] + starts[4]) // 2
open(sys.argv[2], "wb").write(text[:cut])
PY
cp "$work/rods/dump.rods" "$work/rods/dump.rods_local" "$data/"
cp "$work/insert/dump.insert" "$data/"
echo "test data written to $data"
