#!/usr/bin/env bash
# Benchmark of the in-process engine against fleet size (default scenario, N gliders). Prints figures.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module bench_engine.sh glider_mission.bench_engine "$@"
