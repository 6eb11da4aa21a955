#!/usr/bin/env bash
# Republish a recorded bag with /clock (what `ros2 bag play --clock` does), for the pip-only install:
#   replay.sh BAG [--rate R] [--start T] [--topics TOPIC ...] [--loop]
# --rate is simulated seconds per wall second (default 100; 0 = as fast as possible).
# See --help and docs/tools.md. Exit status: 0 done; 1 nothing replayable; 2 bad argument
# or no bag; 3 truncated bag (run bag.sh repair BAG).
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module replay.sh glider_bag.ros.replay "$@"
