#!/usr/bin/env bash
# Prints the glider plant's calibration (linearised Ad, Bd vs the paper, steady glide,
# buoyancy loss, energy per hour, current speed per preset). See --help.
set -euo pipefail
case "${1:-}" in
  -h|--help)
    cat <<'EOF_USAGE'
Usage: bringup_scripts/plant_check.sh [--json] [--seed N]

Prints the calibration a user should see before trusting the plant: the plant's
linearised Ad, Bd (one 10 s step, by central differences of the real step) beside
the paper's with the relative error of every entry; the steady glide speed and
angle; the buoyancy loss at 500 and 1000 m; the energy per hour cruising and
dormant (25 h glides); the current speed range of each preset.
  --json     also print every figure as one JSON object on the last line
  --seed N   seed of the preset current realisations (default 1664)
Exit status: 0, or 2 on a bad argument. Needs bringup_scripts/setup.sh first.
EOF_USAGE
    exit 0 ;;
esac
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module plant_check.sh glider_plant.plant_check "$@"
