#!/usr/bin/env bash
# robocal's kinematics kernels side by side with Pinocchio's (C++, g++ -O3),
# on the same configurations, in the same run: benches/compare/README.md.
#
#   benches/compare/compare.sh            # 100 000 configurations, 11 sweeps, 3 rounds
#   N=20000 SWEEPS=5 ROUNDS=1 benches/compare/compare.sh
#
# Needs python3 with pip, g++, and valgrind for the instruction counts
# (skipped when absent). Pinocchio and its headers come from PyPI (`pin`,
# with Eigen's and urdfdom's headers as cmeel packages) into a virtual
# environment under $WORK; the configurations are generated there too and
# never enter the repository.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)
N=${N:-100000}
SWEEPS=${SWEEPS:-11}
ROUNDS=${ROUNDS:-3}
WORK=${WORK:-$repo/target/compare}
mkdir -p "$WORK"

if [ ! -x "$WORK/venv/bin/python" ]; then
    python3 -m venv "$WORK/venv"
    "$WORK/venv/bin/pip" install -q pin cmeel-eigen cmeel-urdfdom-headers
fi
prefix=$("$WORK/venv/bin/python" -c 'import cmeel, os; print(os.path.join(os.path.dirname(cmeel.__path__[0]), "cmeel.prefix"))')
version=$("$WORK/venv/bin/python" -c 'import pinocchio; print(pinocchio.__version__)')
if [ ! -x "$WORK/pinocchio_kernels" ] || [ benches/compare/pinocchio_kernels.cpp -nt "$WORK/pinocchio_kernels" ]; then
    # The definitions Pinocchio's CMake package exports (lib/cmake/pinocchio),
    # without its pre-instantiated templates: the kernels are compiled here, at -O3.
    g++ -O3 -DNDEBUG -std=c++17 \
        -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
        -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
        -DPINOCCHIO_WITH_URDFDOM -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 \
        -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0 \
        -I"$prefix/include" -I"$prefix/include/eigen3" \
        -I"$prefix/include/urdfdom_headers" -I"$prefix/include/urdfdom" \
        benches/compare/pinocchio_kernels.cpp -o "$WORK/pinocchio_kernels" \
        -L"$prefix/lib" -lpinocchio_parsers -lpinocchio_default -lurdfdom_model \
        -Wl,-rpath,"$prefix/lib"
fi
cargo build --release -q -p robocal -p robocal-model --example kernels
robocal="$repo/target/release/examples/kernels"
pinocchio="$WORK/pinocchio_kernels"

# configs NAME URDF TIP: N configurations of the chain's joints (header: their
# names, in chain order), uniform in ±2.8 rad, seeded, and the first 10 000.
configs() {
    "$repo/target/release/robocal" dh "$2" --tip "$3" --json >"$WORK/$1.dh.json"
    "$WORK/venv/bin/python" - "$WORK/$1.dh.json" "$WORK/$1.csv" "$WORK/$1.10k.csv" "$N" <<'PY'
import json, random, sys
dh, out, small, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
names = [r["joint"] for r in json.load(open(dh))["rows"]]
rng = random.Random(1)
rows = [",".join(f"{rng.uniform(-2.8, 2.8):.17g}" for _ in names) for _ in range(n)]
for path, k in ((out, n), (small, min(n, 10000))):
    with open(path, "w") as f:
        f.write(",".join(names) + "\n" + "\n".join(rows[:k]) + "\n")
PY
}

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

# instructions PROGRAM NAME URDF TIP OP: per call, from callgrind counts of
# 2 and 1 untimed sweeps over 10 000 configurations.
instructions() {
    command -v valgrind >/dev/null || { echo "-"; return; }
    local counts=()
    for k in 1 2; do
        counts+=("$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$1" "$3" \
            "$WORK/$2.10k.csv" "$5" "untimed:$k" "$4" 2>&1 | sed -nE 's/.*Collected : ([0-9]+).*/\1/p')")
    done
    local n=$(($(wc -l <"$WORK/$2.10k.csv") - 1))
    echo $(((counts[1] - counts[0]) / n))
}

echo "Pinocchio $version (g++ -O3) against robocal $(sed -nE 's/^version = "(.*)"/\1/p' Cargo.toml | head -1), $N configurations, $SWEEPS sweeps x $ROUNDS rounds, thread-CPU medians"
echo
params=()
echo "| arm | operation | robocal | Pinocchio | robocal / Pinocchio | robocal instructions | Pinocchio instructions | ratio |"
echo "|---|---|---|---|---|---|---|---|"
while read -r name urdf tip; do
    configs "$name" "$urdf" "$tip"
    for op in pose jacobian; do
        r_times=() p_times=()
        for _ in $(seq "$ROUNDS"); do
            r_out=$("$robocal" "$urdf" "$WORK/$name.csv" "$op" "$SWEEPS" "$tip")
            p_out=$("$pinocchio" "$urdf" "$WORK/$name.csv" "$op" "$SWEEPS" "$tip")
            r_times+=("$(sed -nE 's/.*median_ns=([0-9.]+).*/\1/p' <<<"$r_out")")
            p_times+=("$(sed -nE 's/.*median_ns=([0-9.]+).*/\1/p' <<<"$p_out")")
        done
        # Both sides sum the tip's x (and J[0,0]) over the configurations:
        # the same chain, the same frame, or the comparison is void.
        r_acc=$(sed -nE 's/.*acc=([-0-9.e+]+).*/\1/p' <<<"$r_out")
        p_acc=$(sed -nE 's/.*acc=([-0-9.e+]+).*/\1/p' <<<"$p_out")
        awk -v a="$r_acc" -v b="$p_acc" 'BEGIN { d = a - b; if (d < 0) d = -d;
            s = (a < 0 ? -a : a) + 1; exit !(d <= 1e-5 * s) }' ||
            { echo "$name $op: robocal and Pinocchio disagree (sums $r_acc, $p_acc)" >&2; exit 1; }
        r=$(printf '%s\n' "${r_times[@]}" | median)
        p=$(printf '%s\n' "${p_times[@]}" | median)
        ri=$(instructions "$robocal" "$name" "$urdf" "$tip" "$op")
        pi=$(instructions "$pinocchio" "$name" "$urdf" "$tip" "$op")
        label=$([ "$op" = pose ] && echo "pose alone" || echo "pose + joint Jacobian")
        awk -v n="$name" -v l="$label" -v r="$r" -v p="$p" -v ri="$ri" -v pi="$pi" 'BEGIN {
            ratio = (pi + 0 > 0 && ri + 0 > 0) ? sprintf("%.2f", ri / pi) : "-";
            printf "| %s | %s | %.0f ns | %.0f ns | %.2f | %s | %s | %s |\n", n, l, r, p, r / p, ri, pi, ratio }'
    done
    params+=("| $name | $(instructions "$robocal" "$name" "$urdf" "$tip" parameters) |")
done <<ARMS
ur5 $repo/tests/data/vendor/ur5_robot.urdf tool0
panda $repo/tests/data/vendor/panda.urdf panda_hand
iiwa14 $repo/tests/data/vendor/kuka_iiwa14.urdf lbr_iiwa_link_7
ARMS
echo
echo "robocal alone: pose + 6 x (12 + 4n) parameter Jacobian (Pinocchio has no such kernel)"
echo
echo "| arm | instructions |"
echo "|---|---|"
printf '%s\n' "${params[@]}"
