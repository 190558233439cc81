#!/usr/bin/env bash
# Check tools/export_dists_weights.py with one or more PyTorch installations (throwaway venvs,
# never CI): each exports the weights with a randomly initialised VGG16 (no download; the
# DISTS alpha/beta come from the installed dists-pytorch, a legacy pickle that PyTorch >= 2.6
# refuses by default), prints DISTS_pytorch's score of two fixtures with them, and compares it
# with `dgmn metric --metric dists` on the same file. The exported files of all interpreters
# must be identical.
#
#   tools/check_dists_exporter.sh PYTHON [PYTHON...]
#
# Checked 2026-12-20 with torch 2.16.0 / torchvision 0.29.2 and torch 2.1.2 / torchvision 0.16.2
# (Python 3.11): the same file, DISTS_pytorch 0.009607, dgmn 0.009608.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 1 ] || { echo "usage: tools/check_dists_exporter.sh PYTHON [PYTHON...]" >&2; exit 2; }
cargo build -q --release -p dgmn-cli
a=fixtures/droplets/X1.png
b=fixtures/droplets/X3.png
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
first=""
status=0
for py in "$@"; do
    ver=$("$py" -c 'import torch, torchvision; print(torch.__version__, torchvision.__version__)')
    out="$tmp/w-$(echo "$ver" | tr ' +/' '___').safetensors"
    ref=$("$py" tools/export_dists_weights.py --random-init --out "$out" --check "$a" "$b" | sed -n 's/^DISTS_pytorch: //p')
    ours=$(target/release/dgmn metric --metric dists --dists-weights "$out" "$a" "$b")
    ok=$(python3 -c "print('ok' if abs($ref - $ours) < 1e-4 else 'MISMATCH')")
    echo "torch/torchvision $ver: DISTS_pytorch $ref, dgmn $ours: $ok"
    [ "$ok" = ok ] || status=1
    if [ -z "$first" ]; then
        first=$out
    elif ! cmp -s "$first" "$out"; then
        echo "the exported file differs from the first interpreter's"
        status=1
    fi
done
exit $status
