#!/usr/bin/env bash
# Benchmark of the glider plant: 25 h missions for several fleet sizes. Prints figures.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module bench_plant.sh glider_plant.bench "$@"
