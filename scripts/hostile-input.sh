#!/usr/bin/env bash
# Runs every case of issue 23 against the release binary and checks how each ends: exit 2 with a
# message naming the input (or 141 for a closed pipe, or a correct result), and no partial or
# temporary file left in the case's directory. Prints one line per case; exits non-zero if any
# case ends otherwise. Needs ../shared (the encounter models and the DAIDALUS scenarios).
#
#   cargo build --release -p casx-cli && scripts/hostile-input.sh
set -uo pipefail
cd "$(dirname "$0")/.."
casx="$PWD/target/release/casx"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failed=0
tiny_sweep=(sweep --logic horizontal-tiny --sets llcem:50,opsuit:50 --bootstrap-resamples 20)

# case NAME EXPECTED_EXIT EXPECTED_TEXT -- COMMAND...: runs it in its own directory.
case_() {
    local name=$1 code=$2 text=$3
    shift 4
    local dir="$work/$(echo "$name" | tr -c 'a-zA-Z0-9' '_')"
    mkdir -p "$dir"
    (cd "$dir" && "$@" >"$dir.out" 2>"$dir.err")
    local got=$?
    local leftovers
    leftovers=$(find "$dir" -name '.tmp*' | head -1)
    if [[ $got == "$code" ]] && grep -qF -- "$text" "$dir.err" "$dir.out" && [[ -z $leftovers ]]; then
        echo "ok    $name: exit $got"
    else
        echo "FAIL  $name: exit $got (expected $code, \`$text\`) $leftovers"
        head -3 "$dir.err"
        failed=1
    fi
}

case_ "tau_layers=i64::MAX" 2 "solve.tau_layers" -- "$casx" "${tiny_sweep[@]}" --vary solve.tau_layers=9223372036854775807 --out r
case_ "tau_layers=2^32" 2 "must be 1 to 10000" -- "$casx" "${tiny_sweep[@]}" --vary solve.tau_layers=4294967296 --out r
case_ "tau_layers=100000" 2 "must be 1 to 10000" -- "$casx" "${tiny_sweep[@]}" --vary solve.tau_layers=100000 --out r
case_ "warm_start=1e9" 2 "solve.warm_start_iterations" -- "$casx" "${tiny_sweep[@]}" --vary solve.warm_start_iterations=1000000000 --out r
case_ "range of 1e9 points" 2 "from 2 to 10000" -- "$casx" "${tiny_sweep[@]}" --vary reward.alert_cost=1e-4..1e-3:1000000000 --out r
case_ "lhs:1e9" 2 "lhs:N with N from 1 to 10000" -- "$casx" "${tiny_sweep[@]}" --vary reward.alert_cost=1e-4..1e-3 --sample lhs:1000000000 --out r
case_ "100,000 thresholds" 2 "from 2 to 10000" -- "$casx" "${tiny_sweep[@]}" --vary online.alert_threshold=0..0.1:100000 --out r
case_ "grid of 100 x 1000" 2 "the grid has 100 x 1000 points" -- "$casx" "${tiny_sweep[@]}" --vary reward.alert_cost=1e-4..1e-3:100 --vary online.alert_threshold=0..0.1:1000 --out r
case_ ":log:log" 2 ":log twice" -- "$casx" "${tiny_sweep[@]}" --vary reward.alert_cost=1e-4..1e-3:4:log:log --out r
case_ "--sets llcem:u64::MAX" 2 "from 1 to 1000000000" -- "$casx" sweep --logic horizontal-tiny --vary online.alert_threshold=0,0.02 --sets llcem:18446744073709551615 --out r
case_ "study --n-llcem u64::MAX" 2 "--n-llcem must be 1 to 1000000000" -- "$casx" study --tiny --n-llcem 18446744073709551615 --out d
case_ "generate --n u64::MAX" 2 "1 to 1000000000" -- "$casx" encounters generate --model headon --n 18446744073709551615 --out s.casxe
case_ "duration_s=1e9" 2 "duration_s" -- "$casx" encounters generate --model headon --n 20 --param duration_s=1e9 --out s.casxe
case_ "100,000 kt" 2 "own_speed_kt" -- "$casx" encounters generate --model headon --n 5 --param own_speed_kt=100000 --out s.casxe
case_ "altitude -100,000 ft" 2 "altitude_ft" -- "$casx" encounters generate --model headon --n 5 --param altitude_ft=-100000 --out s.casxe
case_ "hmd_ft=-100 (signed: the other side)" 0 "wrote 5 headon encounters" -- "$casx" encounters generate --model headon --n 5 --param hmd_ft=-100 --out s.casxe
case_ "--pilot-delay 1e300,3" 2 "--pilot-delay" -- "$casx" "${tiny_sweep[@]}" --vary online.alert_threshold=0 --pilot-delay 1e300,3 --out r

# --out naming a FIFO, a device, a directory.
mkfifo "$work/fifo"
mkdir -p "$work/adir"
case_ "--out FIFO (solve)" 2 "is a FIFO" -- "$casx" solve --logic speed-tiny --out "$work/fifo"
case_ "--out device (generate)" 2 "/dev/null is a device" -- "$casx" encounters generate --model headon --n 3 --out /dev/null
case_ "--out directory (solve)" 2 "is a directory" -- "$casx" solve --logic speed-tiny --out "$work/adir"

# .daa values (refused by name).
daa=../shared/data/daidalus-scenarios/H1.daa
sed '4s/-600.000000000000000/NaN/' "$daa" >"$work/nan.daa"
sed '4s/-600.000000000000000/1e400/' "$daa" >"$work/big.daa"
sed '4s/^Intruder, 34.557536610000000/Intruder, 95.0/' "$daa" >"$work/lat.daa"
(head -4 "$daa"; sed -n 4p "$daa"; tail -n +5 "$daa") >"$work/dup.daa"
for f in nan big lat dup; do
    case_ ".daa $f" 2 "$f.daa" -- "$casx" encounters generate --model "daa:$work/$f.daa" --n 5 --out s.casxe
done

# Operating-point files (a tiny study applies them before any work).
op=crates/sweep/operating-points/horizontal.json
sed 's/"kind": "horizontal"/"kind": "speed"/' "$op" >"$work/relabelled.json"
sed '0,/"seed": 1,/s//"seed": 1, "seed": 2,/' "$op" >"$work/duplicate.json"
sed '0,/"llcem_risk_ratio": 0.1232841679062822/s//"llcem_risk_ratio": -0.5/' "$op" >"$work/negative.json"
case_ "op file relabelled speed" 2 "is a horizontal preset" -- "$casx" study --tiny --operating-point "$work/relabelled.json" --out d
case_ "op file of the full grid on tiny" 2 "is a sweep of \`horizontal\`, and the study flies \`horizontal-tiny\`" -- "$casx" study --tiny --operating-point "$PWD/$op" --out d
case_ "op file duplicate key" 2 "duplicate field \`seed\`" -- "$casx" study --tiny --operating-point "$work/duplicate.json" --out d
case_ "op file negative risk ratio" 2 "llcem_risk_ratio = -0.5" -- "$casx" study --tiny --operating-point "$work/negative.json" --out d

# Closed pipes: quiet exit 141, the study finishes.
"$casx" study --tiny --seed 1 --out "$work/piped" 2>&1 | head -1 >/dev/null
code=${PIPESTATUS[0]}
if [[ $code == 141 && -f $work/piped/results.csv ]]; then echo "ok    study 2>&1 | head -1: exit 141, results written"; else echo "FAIL  study | head -1: exit $code"; failed=1; fi
"$casx" "${tiny_sweep[@]}" --vary online.alert_threshold=0,0.02 --out "$work/swept" | head -c 0
code=${PIPESTATUS[0]}
if [[ $code == 141 && -f $work/swept/sweep.html ]]; then echo "ok    sweep | head -c 0: exit 141, sweep written"; else echo "FAIL  sweep | head -c 0: exit $code"; failed=1; fi

# Resume after damage: every damaged run file is flown again to the same results.
"$casx" study --tiny --seed 1 --out "$work/clean" >/dev/null 2>&1
run="$work/piped/runs/llcem-eu-s.csv"
for damage in "sed -i \$d" "sed -i 3p" "sed -i 3{h;d};5G" "sed -i 4s/,0\./,9./"; do
    $damage "$run"
    "$casx" study --tiny --seed 1 --out "$work/piped" >/dev/null 2>"$work/resume.err"
    if cmp -s "$work/piped/results.csv" "$work/clean/results.csv" && grep -q "does not match its seal" "$work/resume.err"; then
        echo "ok    resume after \`$damage\`: flown again, results.csv identical"
    else
        echo "FAIL  resume after \`$damage\`"
        failed=1
    fi
done
exit $failed
