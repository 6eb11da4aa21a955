#!/usr/bin/env bash
# The main command. What it does TODAY: sets the workspace up when needed and runs
# the DDS preflight check of every glider_msgs interface between two processes.
# It does not fly a mission yet: the simulator, controllers and leader nodes come
# with later issues (see README.md, "Status").
set -euo pipefail

usage() {
  cat <<'EOF_USAGE'
Usage: bringup_scripts/run_mission.sh [--help]

Status: no mission can be flown yet. This command
  1. runs bringup_scripts/setup.sh (quick when up to date),
  2. runs the preflight check: every glider_msgs message type is published by one
     process and received intact by another over DDS, in both directions,
     in the ROS_DOMAIN_ID of bringup_scripts/env.sh (default 17, localhost only),
  3. exits with status 3 ("no mission engine yet") when the preflight passed.

Exit status: 3 after a passed preflight (nothing flown), 1 if setup or the
preflight failed, 2 on a bad argument.
EOF_USAGE
}

for arg in "$@"; do
  case "$arg" in
    -h|--help) usage; exit 0 ;;
    *) echo "run_mission.sh: unknown argument '$arg' (allowed: --help)" >&2; exit 2 ;;
  esac
done

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
bringup_scripts/setup.sh || { echo "run_mission.sh: setup failed" >&2; exit 1; }
# shellcheck disable=SC1091
. bringup_scripts/env.sh
echo "[run_mission] preflight: glider_msgs over DDS"
if ! python bringup_scripts/lib/interface_check.py check; then
  echo "run_mission.sh: preflight failed: DDS does not carry the interfaces intact on this machine" >&2
  exit 1
fi
echo "[run_mission] preflight passed. No mission was flown: the mission engine and nodes are not implemented yet." >&2
exit 3
