#!/usr/bin/env bash
# Installs the Debian packages PanoMan Studio needs, if any are missing.
# Usage: scripts/install-deps.sh [--tests] [--fuzz]
# Runs apt-get as root, or through sudo when not root. Installs nothing that is already there.
# With --tests it also installs the test tools: GoogleTest, numpy, and Node.js with the npm
# packages of tests/js (the Khronos glTF-Validator), pinned by tests/js/package-lock.json, and
# Blender (Debian's, 3.4), whose glTF importer scripts/blender-check.sh runs on the exports.
# With --fuzz it also installs clang and its runtime libraries (libFuzzer, ASan, UBSan) for the
# fuzz targets of tests/fuzz (scripts/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
tests=false
fuzz=false
for arg in "$@"; do
  case "$arg" in
    --tests) tests=true ;;
    --fuzz) fuzz=true ;;
    *) echo "usage: scripts/install-deps.sh [--tests] [--fuzz]" >&2; exit 2 ;;
  esac
done

packages=(
  cmake g++ make pkg-config
  libeigen3-dev libsuitesparse-dev libopenblas0-pthread libceres-dev
  libzip-dev zipcmp zipmerge ziptool libpugixml-dev nlohmann-json3-dev libcli11-dev
  libstb-dev libtinygltf-dev libopenmesh-dev assimp-testmodels libcgal-dev
  libglfw3-dev libimgui-dev libglm-dev libepoxy-dev libgl-dev libgl1-mesa-dri libglx-mesa0
  xvfb xauth
)
if $tests; then
  packages+=(libgtest-dev python3-numpy blender)
  if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    packages+=(nodejs npm)
  fi
fi
if $fuzz; then
  packages+=(clang libclang-rt-14-dev)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -gt 0 ]]; then
  echo "Installing Debian packages: ${missing[*]}"
  if [[ $(id -u) -eq 0 ]]; then
    sudo=()
  elif command -v sudo >/dev/null 2>&1; then
    sudo=(sudo)
  else
    echo "error: missing packages ${missing[*]}; run this script as root or install sudo" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The npm packages of the tests, exactly as tests/js/package-lock.json pins them.
if $tests && [[ ! -d tests/js/node_modules/gltf-validator ]]; then
  for tool in node npm; do
    if ! command -v "$tool" >/dev/null 2>&1; then
      echo "error: '$tool' is not on PATH after installing nodejs and npm; install Node.js" >&2
      exit 1
    fi
  done
  echo "Installing npm packages of tests/js (npm ci)"
  npm ci --prefix tests/js --no-audit --no-fund --loglevel=error
fi
