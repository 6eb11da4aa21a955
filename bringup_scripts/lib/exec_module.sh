# Sourced by the bringup_scripts wrappers: exec_module SCRIPT_NAME PYTHON_MODULE [ARGS...]
# checks that the workspace is set up, sources env.sh and runs the module in its place.
exec_module() {
  local script=$1 module=$2
  shift 2
  local repo
  repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
  if [ ! -f "$repo/install/setup.bash" ]; then
    echo "$script: the workspace is not set up; run bringup_scripts/setup.sh first" >&2
    exit 1
  fi
  # shellcheck disable=SC1091
  . "$repo/bringup_scripts/env.sh"
  exec python -m "$module" "$@"
}
