#!/bin/sh
# clients.nanovdb_tools: writes a .nvdb (vdb_bake_nanovdb_sample) and reads it with NanoVDB's
# own tools. Usage: nanovdb_tools.sh SAMPLE SCENE OUT.nvdb NANOVDB_PRINT NANOVDB_VALIDATE
# Exit 77 (skipped) when a tool is not executable.
set -u
sample=$1 scene=$2 out=$3 print=$4 validate=$5
for t in "$print" "$validate"; do
    if [ ! -x "$t" ]; then echo "SKIPPED: $t is not executable (Debian: libnanovdb-tools)"; exit 77; fi
done
rm -f "$out"
"$sample" "$scene" "$out" || { echo "FAIL: the sample export failed"; exit 1; }
# Every grid: magic, version, checksum, types, node pointers (GridValidator).
checked=$("$validate" -v "$out") || { echo "$checked"; echo "FAIL: nanovdb_validate exited $?"; exit 1; }
echo "$checked"
grids=$(echo "$checked" | sed -n 's/.*contains the following matching \([0-9]*\) grid.*/\1/p')
passed=$(echo "$checked" | grep -c '^Grid named ".*": passed$')
if [ -z "$grids" ] || [ "$passed" != "$grids" ] || echo "$checked" | grep -qi "fail"; then
    echo "FAIL: nanovdb_validate passed $passed of ${grids:-?} grids"
    exit 1
fi
listing=$("$print" -l "$out") || { echo "FAIL: nanovdb_print failed"; exit 1; }
echo "$listing"
fail=0
# name and type of each grid the layout promises (docs/CACHE_FORMAT.md, "NanoVDB export")
for want in "cluster_count float" "normal Vec3f" "irradiance Vec3f" "irradiance_back Vec3f" \
    "normal_1 Vec3f" "irradiance_1 Vec3f" "irradiance_back_1 Vec3f" "cluster_pieces int32" \
    "density float FOG" "emission Vec3f" "color Vec3f"; do
    name=${want%% *} type=$(echo "${want#* }" | sed 's/ /[[:space:]]+/g')
    if ! echo "$listing" | grep -Eq "(^|[[:space:]])$name[[:space:]]+$type([[:space:]]|$)"; then
        echo "FAIL: no grid '$name' of type $type in the listing"
        fail=1
    fi
done
[ "$fail" -eq 0 ] && echo "OK: every grid present with its type"
exit "$fail"
