#!/usr/bin/env bash
# The issue #29 interior benchmark: vdb_bake (defaults) and an equal-time Cycles render, each
# against a long Cycles reference of the same glTF-exported room.
#
#   bench/cycles_interior/run.sh                 # uses build/tools/vdb_bake/vdb_bake
#   VDB_BAKE=/path/to/vdb_bake bench/cycles_interior/run.sh
#
# Environment: VDB_BAKE (binary), OUT (work folder, default bench/cycles_interior/out),
# REF_SPP (reference samples, default 2048), WIDTH / HEIGHT (default 256 / 192),
# BPY_PYTHON (Python with the bpy 4.5 wheel, default ~/.cache/vdb_bake/bpy-venv/bin/python),
# BENCH_PYTHON (Python with flip-evaluator, numpy, OpenImageIO; default
# ~/.cache/vdb_bake/bench-venv/bin/python, created with /usr/bin/python3 -m venv when missing).
# Heavy steps run under `nice -n 10`, one at a time. The reference is cached: delete
# $OUT/cycles_$REF_SPP.exr (or room.glb, to rebuild the scene) to redo it.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
VDB_BAKE=${VDB_BAKE:-$ROOT/build/tools/vdb_bake/vdb_bake}
BPY_PYTHON=${BPY_PYTHON:-$HOME/.cache/vdb_bake/bpy-venv/bin/python}
BENCH_PYTHON=${BENCH_PYTHON:-$HOME/.cache/vdb_bake/bench-venv/bin/python}
OUT=${OUT:-$HERE/out}
REF_SPP=${REF_SPP:-2048}
W=${WIDTH:-256}
H=${HEIGHT:-192}
CAM=RoomCamera
NICE=(nice -n 10)
TIME=/usr/bin/time

[[ -x $VDB_BAKE ]] || { echo "run.sh: no vdb_bake binary at $VDB_BAKE (set VDB_BAKE=)" >&2; exit 1; }
[[ -x $BPY_PYTHON ]] || { echo "run.sh: no bpy Python at $BPY_PYTHON (set BPY_PYTHON=)" >&2; exit 1; }
if [[ ! -x $BENCH_PYTHON ]]; then
  venv=$(dirname "$(dirname "$BENCH_PYTHON")")
  echo "== creating $venv (flip-evaluator, numpy, OpenImageIO)"
  /usr/bin/python3 -m venv "$venv"
  "$venv/bin/pip" install -q flip-evaluator numpy OpenImageIO
fi
mkdir -p "$OUT"
cd "$OUT"

echo "== vdb_bake: $VDB_BAKE ($("$VDB_BAKE" --version 2>&1 | head -1))"

# 1. the room
if [[ ! -f room.glb ]]; then
  echo "== building room.glb / room.blend"
  "$BPY_PYTHON" "$HERE/build_room.py" --out "$OUT" --width "$W" --height "$H" --skip-render > build_room.log 2>&1
fi

# 2. the long Cycles reference (cached)
REF=cycles_$REF_SPP.exr
if [[ ! -f $REF ]]; then
  echo "== Cycles reference, $REF_SPP spp (long)"
  "${NICE[@]}" "$BPY_PYTHON" "$HERE/build_room.py" --out "$OUT" --width "$W" --height "$H" \
    --samples "$REF_SPP" --skip-export > "cycles_$REF_SPP.log" 2>&1
fi
echo "   reference: $REF ($(python3 -c "import json;print('%.1f s' % json.load(open('cycles_$REF_SPP.json'))['wall_seconds'])"))"

# 3. vdb_bake at its defaults
echo "== vdb_bake bake"
"${NICE[@]}" $TIME -f "%e" -o bake.time "$VDB_BAKE" bake room.glb -o room_bake.vdb --stats bake_stats.json > bake.log 2>&1
echo "== vdb_bake render"
"${NICE[@]}" $TIME -f "%e" -o render.time "$VDB_BAKE" render room.glb --cache room_bake.vdb --camera "$CAM" \
  --width "$W" --height "$H" -o vdb.exr --stats render_stats.json > render.log 2>&1
grep -i "warning\|note\|error" bake.log render.log || true
BAKE_S=$(tail -1 bake.time)
RENDER_S=$(tail -1 render.time)
TOTAL_S=$(python3 -c "print('%.2f' % ($BAKE_S + $RENDER_S))")
echo "   bake $BAKE_S s + render $RENDER_S s = $TOTAL_S s (wall)"

# 4. Cycles at equal time (Cycles' time limit = vdb_bake's bake + render wall time)
echo "== Cycles, time limit $TOTAL_S s"
"${NICE[@]}" "$BPY_PYTHON" "$HERE/build_room.py" --out "$OUT" --width "$W" --height "$H" \
  --time-limit "$TOTAL_S" --tag cycles_equal_time --skip-export > cycles_equal_time.log 2>&1
EQ_SPP=$(python3 -c "import json;print(json.load(open('cycles_equal_time.json'))['samples_done_last_status'] or '')")
EQ_WALL=$(python3 -c "import json;print('%.2f' % json.load(open('cycles_equal_time.json'))['wall_seconds'])")
echo "   cycles_equal_time.exr: $EQ_WALL s wall (render call), last reported sample $EQ_SPP"

# 4b. Cycles at equal wall time by sample count: Cycles' time limit excludes scene sync and is
# checked only between its sample chunks, so the render above can run well past the limit. This
# run takes N = vdb_bake's wall time / the reference's seconds per sample (its wall / REF_SPP).
MATCH_SPP=$(python3 -c "import json;r=json.load(open('cycles_$REF_SPP.json'));print(max(1, int($TOTAL_S * $REF_SPP / r['wall_seconds'])))")
echo "== Cycles, $MATCH_SPP spp (vdb_bake's wall time at the reference's samples per second)"
"${NICE[@]}" "$BPY_PYTHON" "$HERE/build_room.py" --out "$OUT" --width "$W" --height "$H" \
  --samples "$MATCH_SPP" --tag cycles_equal_spp --skip-export > cycles_equal_spp.log 2>&1
echo "   cycles_equal_spp.exr: $(python3 -c "import json;print('%.2f' % json.load(open('cycles_equal_spp.json'))['wall_seconds'])") s wall (render call)"

# 5. metrics
echo "== vdb_bake vs reference"
"$BENCH_PYTHON" "$HERE/compare.py" vdb.exr "$REF" --json vdb_vs_ref.json --png-dir png
echo "== equal-time Cycles vs reference"
"$BENCH_PYTHON" "$HERE/compare.py" cycles_equal_time.exr "$REF" --json cycles_equal_time_vs_ref.json --png-dir png
echo "== equal-wall-time ($MATCH_SPP spp) Cycles vs reference"
"$BENCH_PYTHON" "$HERE/compare.py" cycles_equal_spp.exr "$REF" --json cycles_equal_spp_vs_ref.json --png-dir png

python3 - "$BAKE_S" "$RENDER_S" "$EQ_SPP" "$REF_SPP" "$MATCH_SPP" <<'EOF'
import json, sys
bake, render, eq_spp, ref_spp, match_spp = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3], sys.argv[4], int(sys.argv[5])
s = {"vdb_bake": {"bake_wall_s": bake, "render_wall_s": render, "total_wall_s": bake + render,
                  "metrics": json.load(open("vdb_vs_ref.json"))},
     "cycles_equal_time": {"time_limit_s": round(bake + render, 2),
                           "samples_last_reported": int(eq_spp) if eq_spp else None,
                           "run": json.load(open("cycles_equal_time.json")),
                           "metrics": json.load(open("cycles_equal_time_vs_ref.json"))},
     "cycles_equal_spp": {"samples": match_spp, "run": json.load(open("cycles_equal_spp.json")),
                          "metrics": json.load(open("cycles_equal_spp_vs_ref.json"))},
     "reference": json.load(open(f"cycles_{ref_spp}.json"))}
json.dump(s, open("summary.json", "w"), indent=2)
print("wrote summary.json")
EOF
