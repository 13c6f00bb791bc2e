#!/usr/bin/env bash
# Regenerates docs/images/cornell.png, the README picture, with README command 1's settings.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/cornell.sh
cp out/cornell.png docs/images/cornell.png
