#!/usr/bin/env bash
# Installs the Debian packages PanoMan Studio needs, if any are missing.
# Usage: scripts/install-deps.sh [--tests]
# Runs apt-get as root, or through sudo when not root. Installs nothing that is already there.
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libeigen3-dev libsuitesparse-dev libopenblas0-pthread
  libzip-dev zipcmp zipmerge ziptool libpugixml-dev nlohmann-json3-dev libcli11-dev
  libstb-dev libtinygltf-dev assimp-testmodels libcgal-dev
  libglfw3-dev libimgui-dev libglm-dev libepoxy-dev libgl-dev libgl1-mesa-dri libglx-mesa0
  xvfb xauth
)
if [[ "${1:-}" == "--tests" ]]; then
  packages+=(libgtest-dev python3-numpy)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi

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
