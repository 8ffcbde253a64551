#!/usr/bin/env bash
# Installs the Debian packages Marrow's tests and app need (../shared/PLATFORM.md): lavapipe
# (Mesa's software Vulkan) for headless rendering, and what an eframe window needs under Xvfb.
# Skips apt when everything is there already; needs root (or sudo) otherwise.
set -euo pipefail
pkgs=(mesa-vulkan-drivers xvfb xauth libxcursor1 libxi6 libxkbcommon-x11-0)
# OpenVDB itself reads the .vdb exports back in a test: its Python module and vdb_print
pkgs+=(python3-openvdb libopenvdb-tools)
# the tests' Python tools need venv (Debian's python3 ships without it)
python3 -c "import ensurepip" >/dev/null 2>&1 || pkgs+=(python3-venv)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if ! command -v cargo >/dev/null; then
  echo "error: no Rust toolchain; install Rust 1.95 or newer with rustup (https://rustup.rs), then rerun" >&2
  exit 1
fi
# a private runtime directory silences a harmless warning on every Vulkan instance
if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
  export XDG_RUNTIME_DIR=$(mktemp -d); chmod 700 "$XDG_RUNTIME_DIR"
fi
