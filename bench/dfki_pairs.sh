#!/usr/bin/env bash
# The sim-to-real diagnosis over every ordered pair (TRAIN, HOLDOUT) of the five DFKI
# pendulum runs (README, "Real data"): the verdict line of each, with its confidence.
#   bench/dfki_pairs.sh [DATA_DIR]   (default ../shared/data/real/dfki_simple_pendulum)
set -euo pipefail
cd "$(dirname "$0")/.."
data="${1:-../shared/data/real/dfki_simple_pendulum}"
if [ ! -d "$data" ]; then
  echo "error: $data is not a folder. Fix: give the folder of the DFKI runs (control_method_*/data_measured.csv)." >&2
  exit 2
fi
runs=(energy_shaping ilqr pd_system_identification pd_1nm_torque_limited_swingup_failure gravity_compensation)
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for train in "${runs[@]}"; do
  for holdout in "${runs[@]}"; do
    [ "$train" = "$holdout" ] && continue
    # Exit status 3 (no valid replay) is a result here, printed like a verdict.
    verdict=$( (.venv/bin/sim2real diagnose "$data/control_method_$train/data_measured.csv" \
      --holdout "$data/control_method_$holdout/data_measured.csv" --model drive \
      --params tests/data/dfki_simple_pendulum/drive.yaml \
      --columns t=time,u=torque,q=position,q_dot=velocity --out "$out/$train-$holdout" \
      2>/dev/null || [ $? = 3 ]) | grep -E '^(verdict|confidence|no valid replay)' \
      | paste -sd ' ' -)
    echo "$train -> $holdout: $verdict"
  done
done
