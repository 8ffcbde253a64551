#!/usr/bin/env bash
# Issue 14's whole-process measure: rounds of the Python reference, then each `marrow`
# binary given baking spot_dense at N = 256 with two threads and with one, then N = 512,
# all interleaved so the machine's drift falls on every binary alike.
#
#   scripts/bench-bake.sh BEFORE/marrow AFTER/marrow [ROUNDS]
#
# Needs MARROW_REFERENCE_MESHES (the reference meshes) and ORACLE_PYTHON (a Python with
# ../shared/tools/requirements.txt installed; skipped when unset). Prints one line a run:
# the bake's own per-step clock, then the wall time and peak RSS from /usr/bin/time.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 BEFORE_BIN AFTER_BIN [ROUNDS]" >&2; exit 2; }
mesh="${MARROW_REFERENCE_MESHES:?set MARROW_REFERENCE_MESHES}/spot_dense.glb"
tools="$(dirname "$MARROW_REFERENCE_MESHES")/tools"
rounds="${3:-3}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
run() { # label, bin, threads, N
  local r
  r=$( { RAYON_NUM_THREADS=$3 /usr/bin/time -f 'wall %e s peak %M KiB' "$2" bake "$mesh" -r "$4" --out "$out/x.mlat"; } 2>&1 | tail -2 | tr '\n' ' ')
  echo "$1 N=$4 threads=$3 $r"
}
for i in $(seq "$rounds"); do
  if [ -n "${ORACLE_PYTHON:-}" ]; then
    /usr/bin/time -f "oracle wall %e s" "$ORACLE_PYTHON" "$tools/oracle.py" "$mesh" 256 \
      --winding fast --no-save --no-json --out "$out/oracle" 2>&1 | grep -o "oracle wall.*"
  fi
  for b in before after; do
    bin=$1; [ $b = after ] && bin=$2
    run $b "$bin" 2 256
    run $b "$bin" 1 256
  done
done
for b in before after; do
  bin=$1; [ $b = after ] && bin=$2
  run $b "$bin" 2 512
done
