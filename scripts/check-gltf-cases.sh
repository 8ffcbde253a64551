#!/usr/bin/env bash
# Bakes the glTF corner cases of scripts/gltf-cases.py with marrow and with the reference
# implementation in ../shared/tools, and compares them (a development tool).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-../.venv/bin/python}
OUT=target/gltf-cases
"$PY" scripts/gltf-cases.py "$OUT" > /dev/null
cargo build --release -q -p marrow
status=0
for m in "$OUT"/*.gltf "$OUT"/*.glb; do
  b=$(basename "${m%.*}")
  chan=(--channel stiffness:kPa:10:1:1000:log --map stiffness=../shared/tools/maps/noise.png)
  ./target/release/marrow bake "$m" -r "${N:-48}" "${chan[@]}" -q --out "$OUT/$b.json"
  "$PY" ../shared/tools/oracle.py "$m" --resolution "${N:-48}" "${chan[@]}" --out "$OUT/o_$b" --no-save > /dev/null
  line=$("$PY" ../shared/tools/compare.py "$OUT/$b.json" "$OUT/o_$b/export.json" | tail -1) || status=1
  echo "$b: $line"
done
exit $status
