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
# VTK's own reader for the .vtu test (scripts/read_vtu.py): the vtk wheel alone (its
# optional dependencies are not needed) in a private virtual environment, kept in target/
PYTOOLS=target/pytools
if ! "$PYTOOLS/bin/python" -c "import vtkmodules.vtkIOXML" 2>/dev/null; then
  echo "== python tools (vtk) in $PYTOOLS"
  rm -rf "$PYTOOLS"; mkdir -p target
  python3 -m venv "$PYTOOLS"
  "$PYTOOLS/bin/pip" install -q --no-deps vtk==9.7.2
fi
export MARROW_PYTHON=$PWD/$PYTOOLS/bin/python
# OpenVDB's reader for the .vdb test (scripts/read_vdb.py): Debian's python3-openvdb, in
# the system Python (a venv or pyenv Python does not see it)
export MARROW_VDB_PYTHON=/usr/bin/python3
if ! "$MARROW_VDB_PYTHON" -c "import pyopenvdb" || ! command -v vdb_print >/dev/null; then
  echo "error: python3-openvdb and libopenvdb-tools are needed (scripts/setup-debian.sh installs them)" >&2
  exit 1
fi
echo "== cargo fmt --check"; cargo fmt --all --check
echo "== cargo clippy"; cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== cargo test"; cargo test --workspace --locked
