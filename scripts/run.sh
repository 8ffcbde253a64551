#!/usr/bin/env bash
# Sets up a fresh Debian machine and runs Marrow's main job: the painting application,
# opened on the built-in default character (a humanoid the project's own code generates,
# baked at N = 64). Pass a mesh to open it instead: scripts/run.sh character.glb
# Without a display (a server, CI), run it under Xvfb: xvfb-run -a scripts/run.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup-debian.sh
cargo run --release --locked -p marrow -- "$@"
