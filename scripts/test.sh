#!/usr/bin/env bash
# The whole test suite: the Rust tests of every crate, with the report
# pages checked in headless Chromium (installed here from Debian's packages
# when missing: the browser test fails rather than skips without it); then
# the Python package, built by `pip install ./crates/python` in a fresh
# virtual environment (target/python-venv), imported, and its pytest suite
# (tests/python) run against the command line built above.
#
# One build: the tests run in the release profile, the profile of the
# README's run command (`cargo run --release -p robocal -- run ...`), so the
# dependencies and robocal's libraries built by the one are reused by the
# other, and maturin builds the Python extension in the same target folder
# (also release).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1; then
    echo "installing chromium for the browser tests of report.html" >&2
    log=$(mktemp)
    if ! apt-get install -y -qq chromium >"$log" 2>&1 \
        && ! { apt-get update -qq >>"$log" 2>&1 && apt-get install -y -qq chromium >>"$log" 2>&1; }; then
        cat "$log" >&2
        echo "error: could not install chromium (needs root and Debian's package registry); cargo test --release --workspace runs the tests without the browser check" >&2
        exit 1
    fi
    rm -f "$log"
fi
export CHROMIUM="${CHROMIUM:-$(command -v chromium)}"
export ROBOCAL_REQUIRE_BROWSER=1
cargo test --release --workspace

venv=target/python-venv
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q --disable-pip-version-check "numpy==2.4.6" "pytest==9.2.0"
CARGO_TARGET_DIR="$PWD/target" "$venv/bin/pip" install -q --disable-pip-version-check ./crates/python
"$venv/bin/python" -c "import robocal; print('robocal', robocal.__version__, 'imports')"
ROBOCAL_BIN="$PWD/target/release/robocal" "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/python
