#!/usr/bin/env bash
# Builds PanoMan Studio and runs the main job. Installs missing Debian packages first.
set -euo pipefail
cd "$(dirname "$0")"
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPANOMAN_BUILD_TESTS=OFF
cmake --build build -j"$(nproc)"
mkdir -p out
build/bin/panoman template --out out/template.obj
# The built-in model (synthesis + training, ~11.5 minutes on 2 cores, 7 GB), once.
if [[ ! -f build/share/panoman/panoman-model.npz ]]; then
  build/bin/panoman build-model
fi
build/bin/panoman info
build/bin/panoman pose --beta body.ra.0=0.8 --out out/posed.glb
build/bin/panoman bench --json
