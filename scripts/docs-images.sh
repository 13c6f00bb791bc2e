#!/usr/bin/env bash
# Regenerates the pictures of docs/USER_GUIDE.md: bakes the bundled Cornell box once with the
# built vdb_bake and renders it from the same camera (the scene's "main") with vdb_bake and
# with Blender, into:
#   cornell_gather.png          final gather from the bake (what `vdb_bake render` does by default)
#   cornell_direct_vs_gather.png direct visualization of the cache | final gather, labelled
#   cornell_blender.png         Blender (Cycles, CPU) rendering the .vdb's display grids with
#                               scripts/blender_render.py (the shader recipe of the guide)
#   cornell_blender_vs_direct.png vdb_bake direct | Blender, labelled (the recipe's check)
#   cornell_photons.png         direct visualization of bakes with 2.5e5, 1e6 and 4e6 photons
#   cornell_blender_shaders.png Blender: emission without absorption | the recipe
#   cornell_slice_floor.png     inspect --slice y=0: the floor's irradiance in false colour
# Usage: scripts/docs-images.sh [OUT_DIR]   (default docs/images)
#   VDB_BAKE_BIN        vdb_bake to use (default build-release/, else build/; run
#                       scripts/build.sh build-release Release first)
#   VDB_BAKE_BPY_VENV   bpy venv (default ~/.cache/vdb_bake/bpy-venv; scripts/install-bpy.sh)
#   VDB_BAKE_DOCS_WORK  where the bake and intermediate images go (default out/docs-images)
# Idempotent: every run rebakes and overwrites the same files; with fixed seeds and no metadata
# the PNGs come out byte-identical run to run (checked: two runs, different directories, Blender
# included). Needs oiiotool (Debian openimageio-tools) and the DejaVu Sans font
# (fonts-dejavu-core) for the labels.
# Runtime on the 2-core dev machine: 31 s wall (50 s CPU) idle (session 4, Release build);
# 1 min 50 s while other builds ran on it (load average ~8). The Blender renders are most of it.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-docs/images}
WORK=${VDB_BAKE_DOCS_WORK:-out/docs-images}
VENV=${VDB_BAKE_BPY_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/bpy-venv}
SCENE=data/cornell/cornell.json
SIZE=384

die() { echo "docs-images: error: $*" >&2; exit 1; }

BIN=${VDB_BAKE_BIN:-}
if [ -z "$BIN" ]; then
  for b in build-release/tools/vdb_bake/vdb_bake build/tools/vdb_bake/vdb_bake; do
    if [ -x "$b" ]; then BIN=$b; break; fi
  done
fi
[ -n "$BIN" ] && [ -x "$BIN" ] ||
  die "no vdb_bake in ${BIN:-build-release/ or build/}; run scripts/build.sh build-release Release"
[ -x "$VENV/bin/python" ] || die "no bpy venv at $VENV; run scripts/install-bpy.sh"
command -v oiiotool >/dev/null || die "oiiotool not found; install Debian's openimageio-tools"
FONT=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
if [ ! -f "$FONT" ] && command -v fc-match >/dev/null; then
  FONT=$(fc-match -f '%{file}' 'DejaVu Sans:style=Book' 2>/dev/null || true)
fi
[ -n "$FONT" ] && [ -f "$FONT" ] || die "no DejaVu Sans font (labels); install fonts-dejavu-core"

mkdir -p "$OUT" "$WORK"
start=$SECONDS
step() { echo "docs-images: [$((SECONDS - start))s] $*"; }

# 1. One bake: the README's settings except a coarser grid (128 voxels along the box), so the
#    Blender volume renders quickly; 1e6 photons, seed 1.
step "bake $SCENE -> $WORK/cornell.vdb"
"$BIN" bake "$SCENE" -o "$WORK/cornell.vdb" --resolution 128 --photons 1e6 --seed 1 \
  --stats "$WORK/cornell_bake.json" --quiet

# 2. Two renders from the bake, same camera and size.
step "render --mode gather"
"$BIN" render "$SCENE" --cache "$WORK/cornell.vdb" --mode gather --width $SIZE --height $SIZE \
  -o "$WORK/gather.png" --stats "$WORK/cornell_gather.json" --quiet  # the sample defaults
step "render --mode direct"
"$BIN" render "$SCENE" --cache "$WORK/cornell.vdb" --mode direct --width $SIZE --height $SIZE \
  --spp 4 -o "$WORK/direct.png" --quiet

# 3. Blender renders the display grids of the same file: the guide's recipe, and for contrast
#    emission without absorption (logs kept: Cycles prints a line per sample).
blender() {  # blender OUT.png LOG [blender_render.py options]
  local out=$1 log=$2
  shift 2
  if ! "$VENV/bin/python" scripts/blender_render.py "$WORK/cornell.vdb" "$SCENE" "$out" "$@" \
       >"$log" 2>&1; then
    tail -5 "$log" >&2
    die "Blender render failed; full log in $log"
  fi
  grep '^blender_render:' "$log" || true
}
step "Blender (Cycles CPU) via scripts/blender_render.py"
blender "$WORK/blender.png" "$WORK/blender.log" --width $SIZE --height $SIZE --samples 8 \
  --blend "$WORK/cornell_blender.blend"
step "Blender, --shader emit-only (for contrast)"
blender "$WORK/blender_emit_only.png" "$WORK/blender_emit_only.log" --shader emit-only \
  --width 256 --height 256 --samples 8

# 4. Photon count: two more bakes of the same grid, seen with --mode direct (the cache as stored).
for n in 2.5e5 4e6; do
  step "bake --photons $n (photon-count figure)"
  "$BIN" bake "$SCENE" -o "$WORK/cornell_$n.vdb" --resolution 128 --photons "$n" --seed 1 \
    --stats "$WORK/cornell_bake_$n.json" --quiet
  "$BIN" render "$SCENE" --cache "$WORK/cornell_$n.vdb" --mode direct --width $SIZE --height $SIZE \
    --spp 4 -o "$WORK/direct_$n.png" --quiet
  rm -f "$WORK/cornell_$n.vdb"
done

# 5. Labelled panels in a row: a label strip above each, 8 px apart.
panels() {  # panels OUT PANEL_PX IMAGE LABEL [IMAGE LABEL ...]
  local out=$1 px=$2 strip=28 gap=8 font="font=$FONT"
  shift 2
  local n=$(($# / 2)) imgs=() texts=() i=0
  while [ $# -gt 0 ]; do
    imgs=("$1" --resize "${px}x${px}" "${imgs[@]}")  # reversed: see --paste below
    texts+=(--text:x=$((i * (px + gap) + 6)):y=20:size=16:color=1,1,1:"$font" "$2")
    i=$((i + 1))
    shift 2
  done
  local pastes=()
  for ((i = 0; i < n; i++)); do pastes+=(--paste "+$((i * (px + gap)))+$strip"); done
  # oiiotool 2.4's --paste takes the foreground below the background on its stack, so the
  # panels are pushed last-first and the canvas last.
  oiiotool "${imgs[@]}" --create "$((n * px + (n - 1) * gap))x$((px + strip))" 3 "${pastes[@]}" \
    "${texts[@]}" "${STRIP[@]}" -d uint8 -o "$out"
}
# No metadata in the committed files (Blender stamps render times and paths, oiiotool its command
# line), so a rerun gives byte-identical PNGs.
STRIP=(--nosoftwareattrib --eraseattrib ".*")
step "compose $OUT"
cp "$WORK/gather.png" "$OUT/cornell_gather.png"
oiiotool "$WORK/blender.png" "${STRIP[@]}" -o "$OUT/cornell_blender.png"
# Panels of 320 px: two noisy 384 px panels make a PNG over 300 KB.
panels "$OUT/cornell_direct_vs_gather.png" 320 \
  "$WORK/direct.png" "direct visualization (--mode direct)" \
  "$WORK/gather.png" "final gather (--mode gather)"
panels "$OUT/cornell_blender_vs_direct.png" 320 \
  "$WORK/direct.png" "vdb_bake render --mode direct" \
  "$WORK/blender.png" "Blender 4.5 Cycles, display grids"
panels "$OUT/cornell_photons.png" 256 \
  "$WORK/direct_2.5e5.png" "2.5e5 photons" \
  "$WORK/direct.png" "1e6 photons (default)" \
  "$WORK/direct_4e6.png" "4e6 photons"
panels "$OUT/cornell_blender_shaders.png" 256 \
  "$WORK/blender_emit_only.png" "emission only (Density 0)" \
  "$WORK/blender.png" "recipe: absorbing shell"

# 6. A slice of the cache: the floor plane (y = 0, voxel layer @0) of the irradiance grid, false
#    colour with its legend (vdb_bake inspect --slice). Its ImageDescription names the work
#    directory, so it is stripped like the others.
step "inspect --slice y=0 (floor irradiance)"
"$BIN" inspect "$WORK/cornell.vdb" --slice y=0 --grid irradiance --quiet -o "$WORK/slice_floor.png"
oiiotool "$WORK/slice_floor.png" "${STRIP[@]}" -o "$OUT/cornell_slice_floor.png"

# How close Blender comes to vdb_bake's direct view (the light itself differs: the bake stores
# reflected light only), and a size check: these files are committed.
oiiotool "$WORK/blender.png" "$WORK/direct.png" --diff 2>/dev/null | grep -E 'Mean error|RMS error' |
  sed 's/^ */docs-images: blender vs direct: /' || true
for f in cornell_gather cornell_direct_vs_gather cornell_blender cornell_blender_vs_direct \
  cornell_photons cornell_blender_shaders cornell_slice_floor; do
  bytes=$(stat -c %s "$OUT/$f.png")
  echo "docs-images: $OUT/$f.png $((bytes / 1024)) KiB"
  [ "$bytes" -le 320000 ] || echo "docs-images: warning: $OUT/$f.png is over 300 KB" >&2
done
step "done"
