#!/usr/bin/env bash
# Runs every parser's fuzz targets (issue 23) with CASES generated inputs each (default 100000),
# one after another on one test thread: the .casxe and .daa readers, the .casxq table reader,
# the logic TOML parser and the --pilot-delay grammar. The normal test run does 2,000 each.
#
#   scripts/fuzz.sh [CASES]
#
# Prints each target's result and time; exits non-zero at the first failure (proptest prints
# the minimal failing input).
set -euo pipefail
cases="${1:-100000}"
cd "$(dirname "$0")/.."
export PROPTEST_CASES="$cases"
targets=(
    "casx-encounters fuzz_parsers"
    "casx-mdp fuzz_table"
    "casx-logics fuzz_config"
    "casx-dynamics fuzz_pilot_delay"
)
for target in "${targets[@]}"; do
    read -r package test <<<"$target"
    cargo test --release -q -p "$package" --test "$test" --no-run
done
for target in "${targets[@]}"; do
    read -r package test <<<"$target"
    start=$(date +%s)
    echo "== $package $test: $cases cases per target"
    cargo test --release -q -p "$package" --test "$test" -- --test-threads 1
    echo "== $package $test: passed in $(( $(date +%s) - start )) s"
done
