#!/usr/bin/env bash
# Prints the glider plant's calibration (linearised Ad, Bd vs the paper, steady glide,
# buoyancy loss, energy per hour, current speed per preset). See --help.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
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
if [ ! -f "$repo/install/setup.bash" ]; then
  echo "plant_check.sh: the workspace is not set up; run bringup_scripts/setup.sh first" >&2
  exit 1
fi
# shellcheck disable=SC1091
. "$repo/bringup_scripts/env.sh"
exec python -m glider_plant.plant_check "$@"
