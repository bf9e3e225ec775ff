#!/usr/bin/env bash
# Builds PanoMan Studio and runs the main job. Installs missing Debian packages first.
set -euo pipefail
cd "$(dirname "$0")"
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPANOMAN_BUILD_TESTS=OFF
cmake --build build -j"$(nproc)"
mkdir -p out
build/bin/panoman template --out out/template.obj
build/bin/panoman bench --json
