#!/usr/bin/env bash
# Instructions per forward simulation, counted by callgrind: repeatable on a shared machine where
# times are not. One `simulate_summary` run (crates/sim/examples/sim_time.rs) is the count of 60
# runs less that of 10, over 50, so start-up and loading cancel.
#   scripts/sim-instructions.sh [VEHICLE CYCLE [MAX_STEP_S]]...   (default: the study vehicle
#   on UDDS, HWFET, US06 and Kathmandu)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "sim-instructions: needs valgrind"; exit 1; }
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
cargo build -q --release -p drivecycle-sim --example sim_time
bin=$CARGO_TARGET_DIR/release/examples/sim_time
count() {
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$1" "$2" "$3" ${4:+"$4"} 2>&1 |
        awk '/Collected/ {print $4}'
}
runs=("$@")
if [ ${#runs[@]} -eq 0 ]; then
    runs=("vehicles/nissan-frontier-ev.toml udds" "vehicles/nissan-frontier-ev.toml hwfet"
          "vehicles/nissan-frontier-ev.toml us06" "vehicles/nissan-frontier-ev.toml kathmandu")
fi
for r in "${runs[@]}"; do
    read -r vehicle cycle step <<<"$r"
    many=$(count "$vehicle" "$cycle" 60 "$step")
    few=$(count "$vehicle" "$cycle" 10 "$step")
    echo "$vehicle $cycle${step:+ max_step_s=$step}: $(( (many - few) / 50 )) instructions a run"
done
