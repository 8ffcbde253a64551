#!/usr/bin/env bash
# What the machine itself takes of issue 14's whole-process bake, whatever Marrow does:
# the floors under the two-thread / one-thread ratio.
#
#   scripts/bench-floors.sh MARROW_BIN [ROUNDS]
#
# 1. The disk: the bytes of spot_dense's N = 256 .mlat written past the page cache
#    (O_DIRECT, as Marrow's exports write) in 1 MiB blocks by 1, 2, 4 and 8 threads at
#    once, each file removed first: the time is the disk's, at every queue depth.
# 2. The process around the bake: each bake's wall time less its own clock's total (the
#    start, and the exit freeing its memory), against `marrow --version`'s wall time.
#
# Needs MARROW_REFERENCE_MESHES and python3. Prints one line per measure.
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 MARROW_BIN [ROUNDS]" >&2; exit 2; }
bin=$1
rounds=${2:-3}
mesh="${MARROW_REFERENCE_MESHES:?set MARROW_REFERENCE_MESHES}/spot_dense.glb"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
"$bin" bake "$mesh" -r 256 --out "$out/x.mlat" -q
python3 - "$out" "$rounds" <<'PY'
import os, mmap, sys, threading, time
out, rounds = sys.argv[1], int(sys.argv[2])
data = open(os.path.join(out, 'x.mlat'), 'rb').read()
B = 1 << 20
blocks = []
for k in range(0, len(data), B):
    m = mmap.mmap(-1, B)  # page-aligned, as O_DIRECT asks
    c = data[k:k + B]
    m[:len(c)] = c
    blocks.append(m)
target = os.path.join(out, 'direct.bin')

def write_all(threads):
    if os.path.exists(target):
        os.unlink(target)
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_DIRECT, 0o644)
    t = time.perf_counter()
    def part(i):
        for k in range(i, len(blocks), threads):
            os.pwrite(fd, blocks[k], k * B)
    ts = [threading.Thread(target=part, args=(i,)) for i in range(threads)]
    for x in ts: x.start()
    for x in ts: x.join()
    os.fsync(fd)
    dt = time.perf_counter() - t
    os.close(fd)
    return dt

print(f'disk: {len(data) / 1e6:.1f} MB written direct in 1 MiB blocks, {os.cpu_count()} cores')
for r in range(rounds):
    print('  ' + ', '.join(f'{q} at once {1000 * write_all(q):.1f} ms' for q in (1, 2, 4, 8)))

PY
for r in $(seq "$rounds"); do
  for t in 2 1; do
    rm -f "$out/y.mlat"
    s=$(date +%s%N)
    total=$(RAYON_NUM_THREADS=$t "$bin" bake "$mesh" -r 256 --out "$out/y.mlat" 2>&1 | grep -o 'total [0-9.]*' | cut -d' ' -f2)
    e=$(date +%s%N)
    s2=$(date +%s%N)
    "$bin" --version >/dev/null
    e2=$(date +%s%N)
    echo "process: $t threads, wall $(( (e - s) / 1000000 )) ms, the bake's clock ${total} s, wall less clock $(awk "BEGIN { print $(( (e - s) / 1000000 )) - 1000 * $total }") ms; --version $(( (e2 - s2) / 1000 )) us"
  done
done
