#!/usr/bin/env bash
# Issue 14's per-step scaling: each `marrow` binary given bakes spot_dense at N = 256 with
# two threads and with one, ROUNDS rounds, all interleaved. Prints each step's median
# (the bake's own clock) at two threads and at one, and the "loss": the two-thread time
# beyond half the one-thread time, which is how long a core waited. Then the whole
# process's one-thread / two-thread ratio of medians and each round's ratio.
#
#   scripts/bench-steps.sh ROUNDS BIN...
#
# Needs MARROW_REFERENCE_MESHES. N = 256 unless N is set.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 ROUNDS BIN..." >&2; exit 2; }
mesh="${MARROW_REFERENCE_MESHES:?set MARROW_REFERENCE_MESHES}/spot_dense.glb"
rounds=$1; shift
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for i in $(seq "$rounds"); do for b in "$@"; do for t in 2 1; do
  s=$(date +%s.%N)
  l=$(RAYON_NUM_THREADS=$t "$b" bake "$mesh" -r "${N:-256}" --out "$out/x.mlat" 2>&1 | grep -a "total")
  e=$(date +%s.%N)
  echo "$b $t wall $(echo "$e - $s" | bc) s, $l"
done; done; done > "$out/runs"
python3 - "$out/runs" "$@" <<'PY'
import sys, re, statistics as st
runs, bins = sys.argv[1], sys.argv[2:]
rows = {}
for line in open(runs):
    b, t = line.split()[:2]
    d = dict((m.group(1), float(m.group(2))) for m in re.finditer(r'(\w+) ([0-9.]+) s', line))
    d['total'] = float(re.search(r'total ([0-9.]+)', line).group(1))
    rows.setdefault((b, t), []).append(d)
keys = list(rows[(bins[0], '2')][0].keys())
print('step (ms)'.ljust(16) + ''.join(f'  #{i} 2t / 1t / loss'.rjust(24) for i in range(len(bins))))
for k in keys:
    line = k.ljust(16)
    for b in bins:
        m2 = 1000 * st.median(r[k] for r in rows[(b, '2')])
        m1 = 1000 * st.median(r[k] for r in rows[(b, '1')])
        line += f'{m2:.0f} / {m1:.0f} / {m2 - m1 / 2:.0f}'.rjust(24)
    print(line)
for i, b in enumerate(bins):
    w2 = [r['wall'] for r in rows[(b, '2')]]
    w1 = [r['wall'] for r in rows[(b, '1')]]
    print(f'#{i} {b}: one thread / two, ratio of medians {st.median(w1) / st.median(w2):.2f}; '
          'per round ' + ' '.join(f'{x / y:.2f}' for x, y in zip(w1, w2)))
PY
