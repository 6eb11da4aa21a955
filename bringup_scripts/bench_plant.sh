#!/usr/bin/env bash
# Benchmark of the glider plant: 25 h missions for several fleet sizes. Prints figures.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ ! -f "$repo/install/setup.bash" ]; then
  echo "bench_plant.sh: the workspace is not set up; run bringup_scripts/setup.sh first" >&2
  exit 1
fi
# shellcheck disable=SC1091
. "$repo/bringup_scripts/env.sh"
exec python -m glider_plant.bench "$@"
