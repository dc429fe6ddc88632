#!/usr/bin/env bash
# Runs every parser's fuzz targets (issue 23) with CASES generated inputs each (default 100000),
# one after another on one test thread: the .casxe and .daa readers, the .casxq table reader,
# the logic TOML parser, the --pilot-delay grammar, the --vary/--sets/--sample grammar, the
# operating-points JSON, study.json and the states CSV of casx policy. The normal test run
# does 2,000 each. Then the resume
# property of the real binary (a damaged output of a tiny study is redone or refused) with
# RESUME_CASES cases (default 64; 8 in the normal test run; each is a tiny study rerun).
#
#   scripts/fuzz.sh [CASES] [RESUME_CASES]
#
# Prints each target's result and time; exits non-zero at the first failure (proptest prints
# the minimal failing input).
set -euo pipefail
cases="${1:-100000}"
resume_cases="${2:-64}"
cd "$(dirname "$0")/.."
export PROPTEST_CASES="$cases"
targets=(
    "casx-encounters fuzz_parsers"
    "casx-mdp fuzz_table"
    "casx-logics fuzz_config"
    "casx-dynamics fuzz_pilot_delay"
    "casx-sweep fuzz_sweep_inputs"
    "casx-study fuzz_study_json"
    "casx-study fuzz_study_spec"
    "casx-logics fuzz_states_csv"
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
cargo test --release -q -p casx-cli --test resume_damage_cli --no-run
start=$(date +%s)
echo "== casx-cli resume_damage_cli: $resume_cases damaged studies"
CASX_RESUME_CASES="$resume_cases" cargo test --release -q -p casx-cli --test resume_damage_cli \
    a_damaged_output_is_redone_or_refused_by_name -- --test-threads 1
echo "== casx-cli resume_damage_cli: passed in $(( $(date +%s) - start )) s"
