#!/usr/bin/env bash
# Byte-identity check of everything the command line writes: runs one list of `whorl`
# commands with two binaries and `cmp`s every output file (.vdb, meshes, pictures, scenes).
# JSON reports hold timings, so they are not compared.
#
#   tools/cmp_outputs.sh OLD_WHORL NEW_WHORL [WORKDIR]
#
# Exit status 0 when every file is identical; otherwise lists the files that differ.
# Expected differences can be listed in CMP_EXPECT_DIFFER (space-separated file names):
# they are reported but do not fail the run.
set -u
old=$(realpath "$1")
new=$(realpath "$2")
work=${3:-$(mktemp -d)}
threads=${CMP_THREADS:-2}
mkdir -p "$work/old" "$work/new"

run_all() {
    local w=$1 dir=$2
    cd "$dir" || exit 2
    local t="--threads $threads"
    set -x
    "$w" build murex --res 96 $t -o murex.vdb --mesh murex.ply --preview murex_preview.png
    "$w" build murex --res 64 $t --fog --half -o murex_fog_half.vdb
    "$w" build murex --res 64 $t --param textures=false -o murex_plain.vdb
    "$w" build anemone --res 96 $t -o anemone.vdb --mesh anemone.ply --preview anemone_preview.png
    "$w" build helix-1000 --res 128 $t -o helix.vdb --mesh helix.glb
    "$w" build helix-1000 --res 128 $t -o helix_tiled.vdb --tile-blocks 1
    "$w" build murex --res 96 $t -o murex_tiled.vdb --tile-blocks 1
    "$w" scene torus -o torus.ron
    "$w" build torus.ron --res 64 $t -o torus.vdb --mesh torus.obj
    "$w" build sphere --voxel-size 0.02 $t -o sphere.vdb
    "$w" build capsule --voxel-size 0.02 $t -o capsule.vdb
    "$w" csg union sphere.vdb capsule.vdb -o csg_union.vdb
    "$w" csg difference capsule.vdb sphere.vdb -o csg_difference.vdb --half
    "$w" contact sphere.vdb capsule.vdb -o contact.vdb
    "$w" contact sphere.vdb capsule.vdb -o contact_rigid.vdb --rigid --alpha 0.25
    "$w" mesh murex.vdb -o murex_mesh.ply
    "$w" mesh murex.vdb -o murex_mesh.obj --no-attributes
    "$w" mesh murex.vdb -o murex_mesh_adapt.glb --adaptivity 0.5
    "$w" mesh contact.vdb -o contact_mesh.ply
    "$w" render murex.vdb -o murex_render.png --exr murex_render.exr --size 320x240
    "$w" render helix-1000 --res 96 -o helix_render.png --size 320x240 $t
    "$w" render anemone --res 96 -o anemone_render.png $t
    "$w" render csg_union.vdb -o csg_render.png --turntable 2 --size 160x120
    "$w" thickness murex.vdb $t -o murex_thickness.vdb --histogram murex_hist.png \
        --mesh murex_thickness.ply --preview murex_thickness.png --min 0.02
    "$w" thickness torus --res 64 $t -o torus_thickness.vdb --preview torus_thickness.png \
        --max-thickness 0.3
    "$w" figures --out figs --only 10.1,10.5 --res 48 --panel-width 96 $t
    set +x
}

# CMP_REUSE_OLD=1 keeps the old binary's outputs of an earlier run in the same WORKDIR.
if [ "${CMP_REUSE_OLD:-0}" != 1 ] || [ ! -f "$work/old.log" ]; then
    rm -rf "$work/old"; mkdir -p "$work/old"
    ( run_all "$old" "$work/old" ) >"$work/old.log" 2>&1
fi
[ "${CMP_OLD_ONLY:-0}" = 1 ] && exit 0
rm -rf "$work/new"; mkdir -p "$work/new"
( run_all "$new" "$work/new" ) >"$work/new.log" 2>&1

status=0
count=0
expect=" ${CMP_EXPECT_DIFFER:-} "
while IFS= read -r f; do
    rel=${f#"$work/old/"}
    count=$((count + 1))
    if [ ! -f "$work/new/$rel" ]; then
        echo "MISSING in new: $rel"; status=1
    elif ! cmp -s "$f" "$work/new/$rel"; then
        if [[ $expect == *" $rel "* ]]; then
            echo "differs (expected): $rel"
        else
            echo "DIFFERS: $rel"; status=1
        fi
    fi
done < <(find "$work/old" -type f ! -name '*.json' | sort)
extra=$(cd "$work/new" && find . -type f ! -name '*.json' | sort | while read -r f; do
    [ -f "$work/old/$f" ] || echo "$f"; done)
[ -n "$extra" ] && { echo "only in new: $extra"; status=1; }
echo "$count files compared in $work (logs: old.log, new.log); status $status"
exit $status
