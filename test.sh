#!/usr/bin/env bash
# Builds PanoMan Studio with its tests and runs all of them. Installs missing Debian packages first.
set -euo pipefail
cd "$(dirname "$0")"
scripts/install-deps.sh --tests
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DPANOMAN_BUILD_TESTS=ON -DPANOMAN_WERROR=ON
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)"
