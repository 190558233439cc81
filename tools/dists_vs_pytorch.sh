#!/usr/bin/env bash
# DISTS per candidate, side by side on one machine: this crate's batched pass (16 candidates
# against one prepared reference, and the same 16 one by one) and DISTS_pytorch's feature forward
# (one image, and per image in a 16-image batch), alternated round by round so both see the same
# load. The Rust side times the whole distance (features and statistics), PyTorch only the VGG16
# features (`forward_once`), which favours PyTorch.
#
#   tools/dists_vs_pytorch.sh PYTHON [ROUNDS]
#
# PYTHON: an interpreter with torch, torchvision and dists-pytorch (a throwaway venv; never CI).
set -euo pipefail
cd "$(dirname "$0")/.."
py=${1:?usage: tools/dists_vs_pytorch.sh PYTHON [ROUNDS]}
rounds=${2:-3}
cargo build -q --release -p dgmn-iqa --example dists_batch_timing
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores; $(uptime | sed 's/.*load/load/')"
for r in $(seq 1 "$rounds"); do
    echo "-- round $r ($(uptime | sed 's/.*load average: //'))"
    target/release/examples/dists_batch_timing 2 16 all | grep "^round 1"
    "$py" tools/time_dists_pytorch.py --threads "$(nproc)" --batch 16 --reps 5
done
