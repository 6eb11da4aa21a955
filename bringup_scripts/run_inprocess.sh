#!/usr/bin/env bash
# One whole mission in one process (scenario, ocean, plant, controllers, comms, leader):
# progress bar, Table 4 indicators beside the paper's, a run record. See --help.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module run_inprocess.sh glider_mission.run_inprocess "$@"
