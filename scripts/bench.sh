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
#    on one thread and on two (RAYON_NUM_THREADS), 11 alternating pairs,
#    and whether the reports are byte-identical.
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
    local ids=() totals=() walls=() rss=() vals=()
    for _ in $(seq "$n"); do
        env "$@" /usr/bin/time -f '%e %M' -o "$work/time" \
            "$bin" run "$config" --out "$work/out" --force --allow-poor -q >/dev/null 2>"$work/err"
        read -r wall kb < <(tail -n 1 "$work/time")
        ids+=("$(python3 -c "import json;print(json.load(open('$work/out/timing.json'))['identify_s'])")")
        totals+=("$(python3 -c "import json;print(json.load(open('$work/out/timing.json'))['total_s'])")")
        vals+=("$(python3 -c "import json;print(json.load(open('$work/out/timing.json'))['validate_s'])")")
        cp "$work/out/timing.json" "$work/last_timing.json"
        walls+=("$wall")
        rss+=("$((kb / 1000))")
    done
    identify=$(stats "${ids[@]}")
    validate=$(stats "${vals[@]}")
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
    [ "$poses" = 100000 ] && cp "$work/last_timing.json" "$work/timing100k.json"
done
echo
echo "Stages of the last 100 000-pose run (timing.json, s):"
python3 -c "import json; print(', '.join(f'{k} {v:.3f}' for k, v in json.load(open('$work/timing100k.json')).items()))"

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
echo "## 3. configs/tiago-mocap.yaml (leave-one-out, 34 folds), one thread and two"
echo
# Alternating, 11 pairs: the machine is shared, and a pair sees the same load.
for i in $(seq 11); do
    for threads in 1 2; do
        RAYON_NUM_THREADS=$threads "$bin" run configs/tiago-mocap.yaml --out "$work/t$threads" \
            --force -q 2>/dev/null
        python3 -c "import json; t = json.load(open('$work/t$threads/timing.json')); print($threads, t['validate_s'], t['total_s'])"
    done
done >"$work/loo"
python3 - "$work/loo" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
for what, col in (("validate_s (the leave-one-out)", 1), ("total_s", 2)):
    one = [float(r[col]) for r in rows if r[0] == "1"]
    two = [float(r[col]) for r in rows if r[0] == "2"]
    m1, m2 = statistics.median(one), statistics.median(two)
    print(f"- {what}: one thread {m1:.3f} s ({min(one):.3f}–{max(one):.3f}), "
          f"two {m2:.3f} s ({min(two):.3f}–{max(two):.3f}): {m1 / m2:.2f} x faster")
PY
if cmp -s "$work/t1/report.json" "$work/t2/report.json"; then
    echo "- report.json byte-identical on one and two threads"
else
    echo "- report.json DIFFERS between one and two threads"
fi
