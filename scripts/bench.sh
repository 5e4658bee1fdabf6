#!/usr/bin/env bash
# The whole-pipeline benchmarks of BENCHMARKS.md, on the release binary:
#
#   scripts/bench.sh            # every table, 5 repeats (3 at 1 000 000 poses)
#   REPEATS=3 scripts/bench.sh
#
# 1. configs/bench-100k.yaml with its poses set to 100 ... 1 000 000: the
#    median and range of identify_s and total_s (timing.json), wall time and
#    peak RSS (GNU time).
# 2. The same 100 000-pose campaign written by `robocal simulate` and
#    calibrated from the file (no validation: the simulated validation poses
#    are not in the file), and with 1 % of it held out (a second fit).
# 3. configs/tiago-mocap.yaml (leave-one-out around BIC forward selection)
#    on one thread and on two (RAYON_NUM_THREADS), and whether the reports
#    are byte-identical.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
REPEATS=${REPEATS:-5}
cargo build --release -q -p robocal
bin="$repo/target/release/robocal"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# stats VALUES...: "median (min–max)".
stats() {
    printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {
        printf "%.3f (%.3f–%.3f)", a[int((NR+1)/2)], a[1], a[NR] }'
}

# measure CONFIG REPEATS [ENV...]: runs it; sets the stats of each column.
measure() {
    local config=$1 n=$2
    shift 2
    local ids=() totals=() walls=() rss=()
    for _ in $(seq "$n"); do
        env "$@" /usr/bin/time -f '%e %M' -o "$work/time" \
            "$bin" run "$config" --out "$work/out" --force --allow-poor -q >/dev/null 2>"$work/err"
        read -r wall kb < <(tail -n 1 "$work/time")
        ids+=("$(python3 -c "import json;print(json.load(open('$work/out/timing.json'))['identify_s'])")")
        totals+=("$(python3 -c "import json;print(json.load(open('$work/out/timing.json'))['total_s'])")")
        walls+=("$wall")
        rss+=("$((kb / 1000))")
    done
    identify=$(stats "${ids[@]}")
    total=$(stats "${totals[@]}")
    wall=$(stats "${walls[@]}")
    peak=$(printf '%s\n' "${rss[@]}" | sort -g | awk '{a[NR]=$1} END {printf "%d (%d–%d)", a[int((NR+1)/2)], a[1], a[NR]}')
}

echo "## 1. configs/bench-100k.yaml, poses varied ($REPEATS runs each; median (min–max))"
echo
echo "| poses | identify_s | total_s | wall s | peak RSS MB |"
echo "|---|---|---|---|---|"
for poses in 100 1000 10000 100000 1000000; do
    sed -e "s/poses: 100000/poses: $poses/" -e "s#\.\./robots/#$repo/robots/#" \
        configs/bench-100k.yaml >"$work/bench.yaml"
    n=$REPEATS
    [ "$poses" -ge 1000000 ] && n=$(( REPEATS < 3 ? REPEATS : 3 ))
    measure "$work/bench.yaml" "$n"
    echo "| $poses | $identify | $total | $wall | $peak |"
done

echo
echo "## 2. The 100 000-pose campaign from a file"
echo
sed -e "s#\.\./robots/#$repo/robots/#" configs/bench-100k.yaml >"$work/sim.yaml"
"$bin" simulate "$work/sim.yaml" --out "$work/campaign.csv" --force >/dev/null
for validation in none "{holdout: 0.01}"; do
    {
        echo "robot: {urdf: $repo/robots/ur5e.urdf}"
        echo "parameters: {identify: [all]}"
        echo "measurements:"
        echo "  type: position"
        echo "  noise: {position: 0.02 mm}"
        echo "  frames: estimate"
        echo "  source: {file: {path: campaign.csv}}"
        [ "$validation" = none ] || echo "validation: $validation"
    } >"$work/file.yaml"
    measure "$work/file.yaml" "$REPEATS"
    echo "- validation $validation: identify_s $identify, total_s $total, wall $wall s, peak RSS $peak MB"
done

echo
declare -a medians
echo "## 3. configs/tiago-mocap.yaml (leave-one-out, 34 folds), one thread and two"
echo
for threads in 1 2; do
    measure configs/tiago-mocap.yaml "$REPEATS" RAYON_NUM_THREADS=$threads
    cp "$work/out/report.json" "$work/report.$threads.json"
    medians[$threads]=${total%% *}
    echo "- $threads thread(s): total_s $total, wall $wall s"
done
awk -v a="${medians[1]}" -v b="${medians[2]}" 'BEGIN { printf "- speed-up on two threads: %.2f x (median total_s)\n", a / b }'
if cmp -s "$work/report.1.json" "$work/report.2.json"; then
    echo "- report.json byte-identical on one and two threads"
else
    echo "- report.json DIFFERS between one and two threads"
fi
