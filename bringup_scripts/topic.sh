#!/usr/bin/env bash
# Topic inspection for the pip-only install (no ros2 CLI), as `ros2 topic` does it:
#   topic.sh list [-t]            the topics (with their types)
#   topic.sh info TOPIC [-v]      type, publisher/subscription counts (with -v their QoS)
#   topic.sh echo TOPIC [--once]  the messages, YAML as ros2 topic echo prints them
#   topic.sh hz TOPIC             the average rate (wall time; --use-sim-time for /clock)
# See --help and docs/tools.md. Exit status: 0 done; 1 nothing to show; 2 bad argument.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module topic.sh glider_bag.ros.topic_tool "$@"
