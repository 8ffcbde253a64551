#!/usr/bin/env bash
# Sets up a fresh Debian machine and runs Marrow's main job. Until the painting application
# lands, that is a bake of the built-in sample character (a humanoid the project's own code
# generates) into out/sample.json, timed step by step.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup-debian.sh
mkdir -p out
cargo run --release --locked -p marrow -- bake --resolution "${RESOLUTION:-128}" --out out/sample.json "$@"
