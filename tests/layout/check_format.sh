#!/usr/bin/env bash
# The library's sources are formatted as .clang-format says: `clang-format --dry-run -Werror`
# over src/ (scripts/install-deps.sh installs Debian's clang-format). Without clang-format the
# test is skipped, saying so (exit 77), unless VDB_BAKE_REQUIRE_FORMAT=1 (.ci/run).
set -euo pipefail
root=${1:?usage: check_format.sh REPO_ROOT}
if ! command -v clang-format > /dev/null; then
  if [ "${VDB_BAKE_REQUIRE_FORMAT:-0}" = 1 ]; then
    echo "check_format: clang-format is not installed (scripts/install-deps.sh installs it)"; exit 1
  fi
  echo "SKIPPED: clang-format is not installed (scripts/install-deps.sh installs it)"; exit 77
fi
cd "$root"
mapfile -t files < <(find src -name '*.cpp' -o -name '*.h' | sort)
clang-format --dry-run -Werror "${files[@]}"
echo "check_format: ${#files[@]} files formatted as .clang-format says"
