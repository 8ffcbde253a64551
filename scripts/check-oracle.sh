#!/usr/bin/env bash
# Checks `marrow bake` against the independent implementation in ../shared/tools on every
# reference mesh (a development tool; needs the tools' Python environment, see README.md).
# Usage: scripts/check-oracle.sh [N] [extra bake/oracle options...]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-64}; shift || true
PY=${PYTHON:-../.venv/bin/python}
MESHES=${MARROW_REFERENCE_MESHES:-../shared/meshes}
TOOLS=../shared/tools
OUT=${OUT:-target/oracle}
mkdir -p "$OUT"
cargo build --release -q -p marrow
status=0
for m in "$MESHES"/*.glb; do
  b=$(basename "$m" .glb)
  chan=(--channel stiffness:kPa:10:1:1000:log --map stiffness=$TOOLS/maps/noise.png)
  case $b in RiggedSimple) chan=(--channel stiffness:kPa:10:1:1000:log);; esac
  open=(); case $b in Suzanne) open=(--open);; esac
  ./target/release/marrow bake "$m" --resolution "$N" "${chan[@]}" "$@" --out "$OUT/$b.json" -q
  "$PY" $TOOLS/oracle.py "$m" --resolution "$N" "${chan[@]}" "$@" --out "$OUT/o_$b" --no-save > /dev/null
  line=$("$PY" $TOOLS/compare.py "$OUT/$b.json" "$OUT/o_$b/export.json" "${open[@]}" | tail -1) || status=1
  echo "$b N=$N $*: $line"
done
exit $status
