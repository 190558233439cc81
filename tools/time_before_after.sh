#!/usr/bin/env bash
# Wall time of two `dgmn` binaries, alternated round by round so both see the same machine load:
# dataset throughput (`dgmn synth`, 16-bit PNG pairs on tmpfs, the paper's parameters and a
# camera model) and fit time (`dgmn fit` of a 230×230 fixture and of a whole JPEG frame). Each
# line: the median over ROUNDS of each binary, and NEW / OLD.
#
#   tools/time_before_after.sh OLD_DGMN NEW_DGMN CAMERA_DIR FRAME.jpg [ROUNDS] [NEW_FIT_CONFIG]
#
# Build OLD_DGMN from the older commit in its own worktree and target directory (a shared target
# directory lets one checkout's artefacts pass for the other's). NEW_FIT_CONFIG (optional) is a
# fit config for the new binary only, e.g. to switch off a step the old one does not have.
set -euo pipefail
old=${1:?usage}; new=${2:?usage}; cam=${3:?usage}; frame=${4:?usage}; rounds=${5:-5}; cfg=${6:-}
cd "$(dirname "$0")/.."
tmp=$(mktemp -d -p /dev/shm)
trap 'rm -rf "$tmp"' EXIT
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) cores, flags:$(grep -o -w -E 'avx2|avx512f' /proc/cpuinfo | sort -u | tr '\n' ' ')load $(cut -d' ' -f1-3 /proc/loadavg)"
t() { local s e; s=$(date +%s.%N); "$@" >/dev/null 2>&1 || { echo "failed: $*" >&2; exit 1; }; e=$(date +%s.%N); echo "$e - $s" | bc; }
declare -A times
cases=(synth_params synth_camera fit_crop fit_frame)
run_case() { # binary tag case
    local b=$1 tag=$2 c=$3 extra=()
    [ "$tag" = new ] && [ -n "$cfg" ] && extra=(--config "$cfg")
    rm -rf "$tmp/o"
    case $c in
        synth_params) t "$b" synth --params configs/params_example.toml --count 2000 --seed 7 --out "$tmp/o" ;;
        synth_camera) t "$b" synth --camera "$cam" --count 1000 --seed 7 --out "$tmp/o" ;;
        fit_crop) t "$b" fit --real fixtures/droplets/X1.png --out "$tmp/o" "${extra[@]}" ;;
        fit_frame) t "$b" fit --real "$frame" --out "$tmp/o" "${extra[@]}" ;;
    esac
}
for r in $(seq 1 "$rounds"); do
    for c in "${cases[@]}"; do
        if [ $((r % 2)) = 1 ]; then order="old new"; else order="new old"; fi
        for tag in $order; do
            b=$old; [ "$tag" = new ] && b=$new
            times[$c,$tag]+="$(run_case "$b" "$tag" "$c") "
        done
    done
    echo "round $r done (load $(cut -d' ' -f1 /proc/loadavg))"
done
med() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
for c in "${cases[@]}"; do
    o=$(echo "${times[$c,old]}" | med); n=$(echo "${times[$c,new]}" | med)
    echo "$c: old $o s, new $n s, new/old $(echo "scale=3; $n / $o" | bc)  (old: ${times[$c,old]}; new: ${times[$c,new]})"
done
