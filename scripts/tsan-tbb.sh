#!/usr/bin/env bash
# Builds Debian's own oneTBB source (the exact version of the installed libtbb12, with Debian's
# patches) with ThreadSanitizer, for scripts/sanitize.sh tsan. Debian ships libtbb uninstrumented,
# which hides the happens-before edges of every parallel_for join from TSan (docs/RELIABILITY.md).
# Only libtbb.so.12 is built; it replaces the system one at run time through LD_LIBRARY_PATH, so
# libopenvdb and libembree3 (both linked against libtbb.so.12) use it too.
# Usage: scripts/tsan-tbb.sh [PREFIX]   (default ~/.cache/vdb_bake/tbb-tsan-<version>)
# Prints the library directory on its last line. Reuses an existing build.
set -euo pipefail
cd "$(dirname "$0")/.."

VERSION=$(dpkg-query -W -f='${Version}' libtbb12 2>/dev/null || true)
if [ -z "$VERSION" ]; then
  echo "tsan-tbb: libtbb12 is not installed (run scripts/install-deps.sh)" >&2
  exit 1
fi
UPSTREAM=${VERSION%%-*}          # 2021.8.0-2+deb12u1 -> 2021.8.0
PREFIX=${1:-${XDG_CACHE_HOME:-$HOME/.cache}/vdb_bake/tbb-tsan-$VERSION}
if [ -f "$PREFIX/lib/libtbb.so.12" ] && [ -f "$PREFIX/.complete" ]; then
  echo "$PREFIX/lib"
  exit 0
fi

# The pool file names and checksums come from Debian's Sources index, so the script follows the
# installed package version instead of hard-coding a tarball.
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
curl -fsSL "$MIRROR/dists/bookworm/main/source/Sources.xz" -o "$WORK/Sources.xz"
xz -dc "$WORK/Sources.xz" |
  awk -v v="$VERSION" '/^Package: /{p=($2=="onetbb")} p&&/^Version: /{ok=($2==v)}
       p&&ok&&/^Checksums-Sha256:/{c=1;next} c&&/^ /{print $1, $3; next} {c=0}' |
  sort -u >"$WORK/files"
if ! grep -q 'orig.tar' "$WORK/files"; then
  echo "tsan-tbb: onetbb $VERSION not found in $MIRROR's bookworm Sources index" >&2
  exit 1
fi
while read -r sum name; do
  case "$name" in *.dsc) continue ;; esac
  curl -fsSL "$MIRROR/pool/main/o/onetbb/$name" -o "$WORK/$name"
  echo "$sum  $WORK/$name" | sha256sum -c --quiet
done <"$WORK/files"

mkdir -p "$WORK/src"
tar -xf "$WORK"/onetbb_"$UPSTREAM".orig.tar.* -C "$WORK/src" --strip-components=1
tar -xf "$WORK"/onetbb_"$VERSION".debian.tar.* -C "$WORK/src"
while read -r patch; do
  case "$patch" in ''|'#'*) continue ;; esac
  patch -d "$WORK/src" -p1 --quiet <"$WORK/src/debian/patches/$patch"
done <"$WORK/src/debian/patches/series"

cmake -S "$WORK/src" -B "$WORK/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=g++ -DCMAKE_C_COMPILER=gcc -DTBB_SANITIZE=thread -DTBB_TEST=OFF \
  -DTBB_EXAMPLES=OFF -DTBB_STRICT=OFF -DTBBMALLOC_BUILD=OFF -DTBB4PY_BUILD=OFF \
  -DCMAKE_INSTALL_PREFIX="$PREFIX" -DCMAKE_INSTALL_LIBDIR=lib >/dev/null
cmake --build "$WORK/build" --parallel "$(nproc)" --target tbb
mkdir -p "$PREFIX/lib"
cp -P "$WORK"/build/*/libtbb.so* "$PREFIX/lib/"
touch "$PREFIX/.complete"
echo "$PREFIX/lib"
