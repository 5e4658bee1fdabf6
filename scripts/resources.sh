#!/usr/bin/env bash
# The benchmark behind the README's table "Memory and time of each
# command": measures each command's peak memory (and the plan's time) at a
# few sizes with GNU time, prints them beside robocal's own estimate, and
# exits 1 if a measurement exceeds its estimate. `robocal run` has its own:
# scripts/memory.sh.
#
#   scripts/resources.sh
#
# Needs GNU time (/usr/bin/time) and python3. Release build, UR5e of
# robots/ (configs/ur5e-sim.yaml: 45 unknowns, one marker).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
cargo build --release -q -p robocal
bin="$repo/target/release/robocal"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0

# peak KB and seconds of a command: sets kb, secs (exit 3, rows flagged
# or a poor verdict, is a result here).
measure() {
    local code=0
    /usr/bin/time -f '%e %M' -o "$work/time" "$@" >/dev/null 2>"$work/err" || code=$?
    if [ "$code" -ne 0 ] && [ "$code" -ne 3 ]; then
        cat "$work/err" >&2
        exit 1
    fi
    read -r secs kb < <(tail -1 "$work/time")
}

# check WHAT MEASURED ESTIMATE UNIT
check() {
    local verdict=ok
    if python3 -c "import sys; sys.exit(0 if $2 <= $3 else 1)"; then :; else
        verdict="OVER THE ESTIMATE"
        fail=1
    fi
    printf '| %s | %s %s | %s %s | %s |\n' "$1" "$2" "$4" "$3" "$4" "$verdict"
}

echo "| what | measured | estimate | |"
echo "|---|---|---|---|"
"$bin" run configs/ur5e-sim.yaml --out "$work/cal" -q --force >/dev/null 2>&1 || true

# compensate: estimate 16 MiB + 5 x text + lines x (448 + 48 x columns) B
for n in 100000 1000000; do
    python3 - "$n" "$work/traj$n.csv" <<'PY'
import random, sys
n, path = int(sys.argv[1]), sys.argv[2]
random.seed(1)
with open(path, "w") as f:
    f.write("joint_1,joint_2,joint_3,joint_4,joint_5,joint_6\n")
    for _ in range(n):
        f.write(",".join(f"{random.uniform(-3, 3):.6f}" for _ in range(6)) + "\n")
PY
    measure "$bin" compensate --calibration "$work/cal" --trajectory "$work/traj$n.csv" -o "$work/comp$n/out.csv" -q
    size=$(stat -c %s "$work/traj$n.csv")
    est=$(python3 -c "print(round((16*2**20 + 5*$size + ($n + 2) * (448 + 48*6)) / 1e6))")
    check "compensate, $n rows × 6 joints ($secs s)" "$((kb * 1024 / 1000000))" "$est" MB
done

# report and export: 16 MiB + 3 x report.json + 2 x residuals.csv; 16 MiB + 5 x calibration.json
"$bin" run configs/bench-100k.yaml --out "$work/b100" -q >/dev/null 2>&1 || true
r=$(stat -c %s "$work/b100/report.json")
c=$(stat -c %s "$work/b100/residuals.csv")
measure "$bin" report "$work/b100"
check "report, 100 000 poses (report.json $((r / 1000000)) MB, residuals.csv $((c / 1000000)) MB; $secs s)" "$((kb * 1024 / 1000000))" "$(python3 -c "print(round((16*2**20 + 3*$r + 2*$c) / 1e6))")" MB
s=$(stat -c %s "$work/b100/calibration.json")
measure "$bin" export "$work/b100" -f dh,joint-origins
check "export, calibration.json of $((s / 1000)) kB ($secs s)" "$((kb * 1024 / 1000000))" "$(python3 -c "print(round((16*2**20 + 5*$s) / 1e6))")" MB

# plan: time candidates x poses x (5 + 0.27 p) us (p = 45), memory 40 x rows x p B a candidate + the run's base
for nk in "5000 30" "20000 30" "20000 120"; do
    set -- $nk
    measure "$bin" plan configs/ur5e-sim.yaml --poses "$2" --candidates "$1" --out "$work/plan" --force
    check "plan, $2 poses from $1 candidates: time" "$secs" "$(python3 -c "print(round($1 * $2 * (5 + 0.27*45) * 1e-6, 1))")" s
    check "plan, $2 poses from $1 candidates: memory" "$((kb * 1024 / 1000000))" "$(python3 -c "print(round((64*2**20 + 40*3*45*$1) / 1e6))")" MB
done
exit $fail
