#!/usr/bin/env bash
# Start one node of the distributed system by hand (another host, or a restart). See --help.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module run_node.sh glider_mission.run_node "$@"
