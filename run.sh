#!/usr/bin/env bash
# Builds PanoMan Studio and opens the editor on the built-in model (building the model first
# when it is missing). Without a display it says so, shows how to run the editor headless and
# does the main job on the command line instead. Installs missing Debian packages first.
set -euo pipefail
cd "$(dirname "$0")"
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPANOMAN_BUILD_TESTS=OFF
cmake --build build -j"$(nproc)"
mkdir -p out
build/bin/panoman template --out out/template.obj
# The built-in model (synthesis + training, ~12 minutes on 2 cores, 7 GB), once.
if [[ ! -f build/share/panoman/panoman-model.npz ]]; then
  build/bin/panoman build-model
fi
build/bin/panoman info
if [[ -n "${DISPLAY:-}" ]]; then
  exec build/bin/panoman-editor
fi
echo
echo "No display (DISPLAY is not set), so the editor cannot open a window here. It runs headless"
echo "under Xvfb with a script of actions and saves a screenshot, for example:"
echo "  xvfb-run -a -s '-screen 0 1280x800x24' build/bin/panoman-editor \\"
echo "      --script scripts/editor-screenshot.json --screenshot out/editor.png"
echo "Doing that now, then the command-line job (pose, benchmark)."
xvfb-run -a -s '-screen 0 1280x800x24' build/bin/panoman-editor \
  --script scripts/editor-screenshot.json --screenshot out/editor.png
echo "wrote out/editor.png"
build/bin/panoman pose --beta body.ra.0=0.8 --out out/posed.glb
build/bin/panoman bench --json
