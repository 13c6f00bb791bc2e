#!/usr/bin/env bash
# Output harness for refactors that must not change a bit: runs one fixed set of jobs with a
# build's CLI and Python module, then compares two such runs grid by grid and pixel by pixel.
#
#   scripts/output_harness.sh run BUILD_DIR OUT_DIR [EXTRA_SCENE.json ...]
#   scripts/output_harness.sh compare OUT_A OUT_B
#
# BUILD_DIR holds tools/vdb_bake/vdb_bake, lib/vdb_bake/libvdb_bake_image.so, python/ and
# tests/vdb_grid_compare (a build tree), or the four files side by side (a saved copy of one).
# The jobs: the Cornell box voxelized, baked at 1 and 2 threads with MIP levels, baked by both
# kd-tree backends, in two shards merged (and a tree merge), with a photon dump; rendered in
# direct, gather (nearest, trilinear, mip) and path modes, from the file and from an in-memory
# bake with its own seed; inspected (JSON report, a slice image, raw values); the same through
# the Python module (bake, render, query, save); exported as glTF, USD and NanoVDB (by builds
# that have `vdb_bake export`). Each extra scene is baked and rendered too.
# compare: .vdb by tests/vdb_grid_compare (grids, transforms, values by bytes), .vdbshard, .npy,
# .glb, .usda and .nvdb byte for byte, images by `idiff -fail 0`, JSON reports with times, memory and paths removed.
set -euo pipefail

locate() {  # locate DIR NAME...: the first of DIR/NAME that exists
    local dir=$1; shift
    for n in "$@"; do [ -e "$dir/$n" ] && { echo "$dir/$n"; return; }; done
    echo "output_harness: none of $* in $dir" >&2; exit 2
}

run() {
    local build out here
    build=$(cd "$1" && pwd); mkdir -p "$2"; out=$(cd "$2" && pwd); shift 2
    here=$(cd "$(dirname "$0")/.." && pwd)
    local vb; vb=$(locate "$build" tools/vdb_bake/vdb_bake vdb_bake)
    export VDB_BAKE_IMAGE_MODULE; VDB_BAKE_IMAGE_MODULE=$(locate "$build" lib/vdb_bake/libvdb_bake_image.so libvdb_bake_image.so)
    local py; py=$(dirname "$(locate "$build" python/vdb_bake.pyi vdb_bake.cpython-311-x86_64-linux-gnu.so python)")
    [ -d "$build/python" ] && py=$build/python
    local scene=$here/data/cornell/cornell.json
    cd "$out"
    rm -f ./*.vdb ./*.vdbshard ./*.png ./*.exr ./*.json ./*.npy ./*.glb ./*.usda ./*.nvdb
    local P=(--photons 200000 --quiet)
    "$vb" voxelize "$scene" -o vox.vdb --resolution 96 --mip-levels 2 --stats vox_stats.json --quiet
    "$vb" bake "$scene" -o bake2.vdb --resolution 96 --mip-levels 2 --threads 2 "${P[@]}" \
        --dump-photons dump.vdb --dump-limit 5000 --stats bake_stats.json
    "$vb" bake "$scene" -o bake1.vdb --resolution 96 --mip-levels 2 --threads 1 "${P[@]}"
    "$vb" bake "$scene" -o half.vdb --resolution 64 --half --grid-style houdini --seed 7 "${P[@]}"
    "$vb" bake "$scene" -o knn.vdb --cache-backend kdtree-knn --knn 30 --photons 50000 --quiet
    "$vb" bake "$scene" -o nn1.vdb --cache-backend kdtree-1nn --photons 50000 --quiet
    "$vb" bake "$scene" --shard s0.vdbshard --shard-index 0/3 --resolution 96 "${P[@]}"
    "$vb" bake "$scene" --shard s1.vdbshard --shard-index 1/3 --resolution 96 "${P[@]}"
    "$vb" bake "$scene" --shard s2.vdbshard --photon-range 133333:66667 --resolution 96 "${P[@]}"
    "$vb" merge s0.vdbshard s1.vdbshard --partial -o s01.vdbshard --quiet
    "$vb" merge s01.vdbshard s2.vdbshard -o merged.vdb --scene "$scene" --mip-levels 2 --quiet \
        --stats merge_stats.json
    local R=(--width 96 --height 96 --quiet)
    "$vb" render "$scene" --cache bake2.vdb --mode direct -o direct.exr "${R[@]}"
    "$vb" render "$scene" --cache bake2.vdb --spp 8 -o gather.exr -o gather.png "${R[@]}" \
        --stats render_stats.json
    "$vb" render "$scene" --cache bake2.vdb --spp 8 --filter trilinear -o tri.exr "${R[@]}"
    "$vb" render "$scene" --cache bake2.vdb --spp 8 --filter mip --mip-bias -0.5 -o mip.exr "${R[@]}"
    "$vb" render "$scene" --cache knn.vdb --spp 4 --knn 20 -o knn.exr "${R[@]}"
    "$vb" render "$scene" --mode path --spp 4 --path-depth 8 -o path.exr --half "${R[@]}"
    "$vb" render "$scene" --spp 4 --photons 50000 --resolution 48 --seed 5 --gather-rays 2 \
        --light-samples 2 -o mem.exr --eye 278,273,-700 --target 278,273,0 --fov 45 "${R[@]}"
    "$vb" inspect bake2.vdb --json > inspect.json
    "$vb" inspect s0.vdbshard --json > inspect_shard.json
    "$vb" inspect bake2.vdb --slice y=100 --grid irradiance -o slice.png --log --quiet
    "$vb" inspect bake2.vdb --slice z=@40 --grid irradiance -o slice_raw.exr --raw --quiet
    if "$vb" export --help > /dev/null 2>&1; then  # builds before `export` existed have none
        "$vb" export bake2.vdb "$scene" -o lit.glb --quiet
        "$vb" export bake2.vdb "$scene" -o lit.usda --no-refine --filter nearest --quiet
        "$vb" export bake2.vdb -o bake.nvdb --quiet
    fi
    PYTHONPATH=$py /usr/bin/python3 - "$scene" <<'EOF'
import sys, numpy as np, vdb_bake
scene = vdb_bake.Scene.load(sys.argv[1])
c = vdb_bake.bake(scene, photons=100000, resolution=64, seed=3, mip_levels=1, output="py_bake.vdb")
img = vdb_bake.render(scene, c, spp=4, width=64, height=64)
np.save("py_render.npy", img)
np.save("py_render_mem.npy", vdb_bake.render(scene, spp=4, width=48, height=48, seed=5))
lo, hi = scene.bounds
rng = np.random.default_rng(1)
p = (np.asarray(lo) + rng.random((500, 3)) * (np.asarray(hi) - np.asarray(lo))).astype(np.float32)
n = np.zeros((500, 3), np.float32); n[:, 1] = 1
np.save("py_query.npy", c.query(p, n, filter="trilinear"))
c.save("py_saved.vdb", grid_style="houdini")
EOF
    local i=0
    for extra in "$@"; do
        i=$((i + 1))
        "$vb" bake "$extra" -o "extra$i.vdb" --photons 300000 --resolution 96 --quiet
        "$vb" render "$extra" --cache "extra$i.vdb" --spp 8 --width 96 --height 72 -o "extra$i.exr" --quiet
        "$vb" render "$extra" --mode path --spp 4 --width 64 --height 48 -o "extra${i}_path.exr" --quiet
    done
    cp "$(locate "$build" tests/vdb_grid_compare vdb_grid_compare)" "$out/.vdb_grid_compare"
    echo "output_harness: $(ls "$out" | wc -l) files in $out"
}

# A JSON report without what legitimately differs between runs: times, memory, paths, commands.
normalized() {
    /usr/bin/python3 - "$1" <<'EOF'
import json, re, sys
DROP = re.compile(r"second|time|rss|memory|per_s|rays_per|command|_file$|^file$|^path$|scene$|"
                  r"output|dump$|shard$|^stats|version|date|created|host|share")
def walk(v):
    if isinstance(v, dict):
        return {k: walk(x) for k, x in v.items() if not DROP.search(k)}
    if isinstance(v, list):
        return [walk(x) for x in v]
    return v
print(json.dumps(walk(json.load(open(sys.argv[1]))), indent=1, sort_keys=True))
EOF
}

compare() {
    local a=$1 b=$2 bad=0 n=0
    for f in "$a"/*; do
        local name; name=$(basename "$f"); local g=$b/$name
        n=$((n + 1))
        if [ ! -e "$g" ]; then echo "MISSING in $b: $name"; bad=1; continue; fi
        case $name in
            *.vdb) "$a/.vdb_grid_compare" "$f" "$g" > /dev/null || { echo "DIFFER: $name"; bad=1; } ;;
            *.exr|*.png) idiff -fail 0 -warn 0 "$f" "$g" > /dev/null || { echo "DIFFER: $name"; bad=1; } ;;
            *.json) cmp -s <(normalized "$f") <(normalized "$g") || { echo "DIFFER: $name"; diff <(normalized "$f") <(normalized "$g") | head -20; bad=1; } ;;
            *) cmp -s "$f" "$g" || { echo "DIFFER: $name"; bad=1; } ;;
        esac
    done
    for g in "$b"/*; do [ -e "$a/$(basename "$g")" ] || { echo "MISSING in $a: $(basename "$g")"; bad=1; }; done
    [ $bad = 0 ] && echo "output_harness: $n outputs identical" || { echo "output_harness: outputs differ"; exit 1; }
}

case ${1:-} in
    run) shift; run "$@" ;;
    compare) shift; compare "$@" ;;
    *) sed -n 2,17p "$0"; exit 2 ;;
esac
