#!/usr/bin/env bash
# Benchmark of the distributed system: one mission over DDS (recorder on) against the
# in-process engine; prints wall, start-up, real-time factor, CPU per node, the executor and
# the largest difference from the engine. See --help.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module bench_mission.sh glider_mission.bench_mission "$@"
