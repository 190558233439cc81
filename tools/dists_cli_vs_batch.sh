#!/usr/bin/env bash
# `dgmn metric --metric dists REF C1…C16` end to end against the in-process batched pass, per
# candidate, alternated round by round so both see the same machine load (issue 24, item 8).
#
# The CLI's cost of a candidate is the slope of its wall time: (t(REF C1…C16) − t(REF C1)) / 15,
# which leaves out what is paid once (process start, weights, the reference's preparation). The
# in-process figure is `PreparedDists::distance_many` on 16 candidates of the same size
# (examples/dists_batch_timing, Winograd F(4×4)). Target: CLI ≤ 1.1 × in-process.
#
#   tools/dists_cli_vs_batch.sh WEIGHTS.safetensors [ROUNDS]
#
# WEIGHTS: any DISTS weights file (speed does not depend on the values), e.g. one made by
# `python tools/export_dists_weights.py --random-init --out FILE` (no download).
set -euo pipefail
cd "$(dirname "$0")/.."
w=${1:?usage: tools/dists_cli_vs_batch.sh WEIGHTS.safetensors [ROUNDS]}
rounds=${2:-5}
cargo build -q --release -p dgmn-cli
cargo build -q --release -p dgmn-iqa --example dists_batch_timing
ref=fixtures/droplets/X1.png
cands=()
for k in 2 3 4 5 6 7 8 9 2 3 4 5 6 7 8 9; do cands+=("fixtures/droplets/X$k.png"); done
now() { date +%s.%N; }
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, flags:$(grep -o -w -E 'avx2|avx512f' /proc/cpuinfo | sort -u | tr '\n' ' ')"
for r in $(seq 1 "$rounds"); do
    t0=$(now)
    target/release/dgmn metric --metric dists --dists-weights "$w" "$ref" "${cands[0]}" >/dev/null
    t1=$(now)
    target/release/dgmn metric --metric dists --dists-weights "$w" "$ref" "${cands[@]}" >/dev/null
    t2=$(now)
    inproc=$(DISTS_WEIGHTS="$w" target/release/examples/dists_batch_timing 1 16 winograd4 \
        | sed -n 's/^round 0 .*batch16 \([0-9.]*\) s\/candidate.*/\1/p')
    awk -v a="$t0" -v b="$t1" -v c="$t2" -v p="$inproc" -v r="$r" -v l="$(cut -d' ' -f1 /proc/loadavg)" 'BEGIN {
        one = b - a; many = c - b; per = (many - one) / 15;
        printf "round %d (load %s): CLI 1 candidate %.3f s, 16 candidates %.3f s, per extra candidate %.3f s; in-process batch16 %.3f s/candidate; ratio %.2f\n", r, l, one, many, per, p, per / p }'
done
