#!/usr/bin/env bash
# Peak memory of `robocal run` against the estimate its resource check makes
# (crates/config/src/limits.rs), and the time and memory of refusing a
# 2 000 000-row file. The README's "Resource limits" figures come from here.
#
#   scripts/memory.sh                # 25 000, 100 000 and 400 000 poses
#   scripts/memory.sh 50000 200000   # other sizes
#
# Needs GNU time (/usr/bin/time) and python3. Campaigns are simulated by
# `robocal simulate`: the UR5e of robots/, one marker, a tracker whose pose
# is estimated, 0.02 mm noise.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(25000 100000 400000)

cargo build --release -q -p robocal
bin="$repo/target/release/robocal"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# A simulated campaign of $1 poses written to $2 (planned with the joint
# zeros alone, so that large campaigns pass the simulation's own check).
simulate() {
    cat >"$work/sim.yaml" <<YAML
robot: {urdf: $repo/robots/ur5e.urdf}
parameters: {identify: [joints.theta]}
measurements:
  type: position
  noise: {position: 0.02 mm}
  frames: estimate
  source:
    simulate:
      seed: 7
      poses: $1
      validation_poses: 0
      random: {length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}
      frame: {xyz: 2100 -500 300 mm, rpy: 0 0 150 deg}
      markers: [30 -20 80 mm]
YAML
    "$bin" simulate "$work/sim.yaml" --out "$2" --force >/dev/null
}

# The run configuration: file $1 (in $work), parameters $2.
run_config() {
    cat >"$work/run.yaml" <<YAML
robot: {urdf: $repo/robots/ur5e.urdf}
parameters: {identify: [$2]}
measurements:
  type: position
  noise: {position: 0.02 mm}
  source: {file: {path: $1}}
YAML
}

# Runs $work/run.yaml into $1 under GNU time; sets status, secs, kb.
timed_run() {
    status=0
    /usr/bin/time -f '%e %M' -o "$work/time" "$bin" run "$work/run.yaml" --out "$1" \
        --force --allow-poor -q >/dev/null 2>"$work/err" || status=$?
    # GNU time puts "Command exited with non-zero status N" first.
    read -r secs kb < <(tail -n 1 "$work/time")
}

# The constants of limits.rs, read from the source so they cannot drift.
constant() {
    sed -nE "s/^pub const $1: u64 = ([0-9]+);/\1/p" crates/config/src/limits.rs
}
per_pose=$(constant BYTES_PER_POSE)
per_row=$(constant BYTES_PER_ROW)
blocks=$(constant STREAMED_BLOCKS)
block_rows=$(sed -nE 's/^pub const BLOCK_ROWS: usize = ([0-9]+);/\1/p' crates/solver/src/problem.rs)
threads=$(constant ESTIMATE_THREADS)
base=$(($(sed -nE 's/^pub const BASE_BYTES: u64 = ([0-9]+) << 20;/\1/p' crates/config/src/limits.rs) << 20))

echo "estimate = poses x $per_pose B + rows x $per_row B + $blocks x $threads threads (a fixed allowance) x ($block_rows + unknowns) x (unknowns + 1) x 8 B + $((base >> 20)) MiB"
printf '%-8s %-13s %-9s %-8s %-13s %-12s %s\n' \
    poses identify unknowns time_s peak_rss_MB estimate_MB rss/estimate
for n in "${sizes[@]}"; do
    simulate "$n" "$work/m$n.csv"
    for id in joints.theta all; do
        run_config "m$n.csv" "$id"
        timed_run "$work/o"
        if [ "$status" -eq 2 ]; then
            printf '%-8s %-13s refused in %s s at %s MB (%s)\n' "$n" "$id" "$secs" \
                "$((kb * 1024 / 1000000))" "$(grep -o 'about [0-9.]* GiB' "$work/err")"
            continue
        fi
        python3 - "$work/o/report.json" "$n" "$id" "$secs" "$kb" "$per_pose" "$per_row" \
            "$blocks" "$threads" "$block_rows" "$base" <<'PY'
import json, sys
report, n, ident, secs, kb = sys.argv[1:6]
per_pose, per_row, blocks, threads, block_rows, base = map(int, sys.argv[6:])
r = json.load(open(report))
u = r["identifiability"]["n_params"]
rows = r["fit"]["readings"] * 3
est = (r["fit"]["poses"] * per_pose + rows * per_row
       + blocks * threads * (block_rows + u) * (u + 1) * 8 + base)
rss = int(kb) * 1024
print(f"{n:<8} {ident:<13} {u:<9} {float(secs):<8.2f} {rss/1e6:<13.0f} {est/1e6:<12.0f} {rss/est:.2f}")
PY
    done
    rm "$work/m$n.csv"
done

# Five copies of a simulated 400 000-pose file: 2 000 000 rows.
simulate 400000 "$work/a.csv"
{
    cat "$work/a.csv"
    for _ in 1 2 3 4; do tail -n +2 "$work/a.csv"; done
} >"$work/m2m.csv"
rm "$work/a.csv"
size=$(($(stat -c %s "$work/m2m.csv") / 1000000))
echo
for id in joints.theta all; do
    run_config m2m.csv "$id"
    timed_run "$work/o2"
    echo "2 000 000 rows ($size MB), identify $id: exit $status in $secs s, peak RSS $((kb * 1024 / 1000000)) MB"
    sed 's/^/  /' "$work/err"
done
