#!/usr/bin/env bash
# Sets up a fresh Debian machine and runs every check CI runs: formatting, clippy with
# warnings denied, and the whole test suite. Tests over the reference meshes run when
# MARROW_REFERENCE_MESHES names their folder (and fail if it names nothing).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/setup-debian.sh
if [ -n "${MARROW_REFERENCE_MESHES:-}" ] && [ -d "$MARROW_REFERENCE_MESHES" ]; then
  export MARROW_REFERENCE_MESHES=$(cd "$MARROW_REFERENCE_MESHES" && pwd)
fi
echo "== cargo fmt --check"; cargo fmt --all --check
echo "== cargo clippy"; cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== cargo test"; cargo test --workspace --locked
