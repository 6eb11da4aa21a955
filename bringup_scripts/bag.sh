#!/usr/bin/env bash
# Look at the rosbag2 (MCAP) bags that recorder_node writes, without ROS tools:
#   bag.sh info BAG [--json]   topics, types, counts, simulated start/end, metadata; see --help.
# Exit status: 0 done; 2 bad argument or no bag; 3 truncated or damaged bag.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module bag.sh glider_mission.bag.cli "$@"
