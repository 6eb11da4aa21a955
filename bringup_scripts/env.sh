# Source this file (bash) to use the workspace by hand:
#     source bringup_scripts/env.sh
# It activates .venv, sources install/setup.bash, and sets the ROS 2 network defaults:
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST  so that nothing spills onto a LAN unless asked
#                                            (set SUBNET, or SYSTEM_DEFAULT, before sourcing);
#   ROS_DOMAIN_ID=17                         unless already set (0..232 allowed);
#   RMW_IMPLEMENTATION=rmw_fastrtps_cpp      the only RMW the wheels ship.
# ROS_SECURITY_ENABLE=true is refused (exit 2): the PyPI Fast DDS is built without DDS-Security,
# and rcl's default strategy (Permissive) would run unsecured without a keystore
# (docs/security.md). Every script that starts nodes sources this file.
# Run bringup_scripts/setup.sh first.

_glider_env_main() {
  local repo
  repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd) || return 1
  if [ ! -x "$repo/.venv/bin/python" ] || [ ! -f "$repo/install/setup.bash" ]; then
    echo "env.sh: the workspace is not set up; run $repo/bringup_scripts/setup.sh first" >&2
    return 1
  fi
  case "${ROS_DOMAIN_ID:-17}" in
    ''|*[!0-9]*)
      echo "env.sh: ROS_DOMAIN_ID='${ROS_DOMAIN_ID}' is not an integer; allowed: 0..232" >&2
      return 2 ;;
  esac
  local domain_id="${ROS_DOMAIN_ID:-17}"
  if [ "${#domain_id}" -gt 3 ] || [ "$domain_id" -gt 232 ]; then
    echo "env.sh: ROS_DOMAIN_ID=${ROS_DOMAIN_ID} is out of range; allowed: 0..232" >&2
    return 2
  fi
  case "${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}" in
    LOCALHOST|SUBNET|OFF|SYSTEM_DEFAULT) ;;
    *)
      echo "env.sh: ROS_AUTOMATIC_DISCOVERY_RANGE='${ROS_AUTOMATIC_DISCOVERY_RANGE}' is not allowed; allowed: LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT" >&2
      return 2 ;;
  esac

  # rcl enables DDS-Security for exactly 'true' and ignores any other value; a user who wrote
  # 1 or TRUE meant it, so only unset, empty and 'false' pass.
  case "${ROS_SECURITY_ENABLE:-}" in
    ''|false) ;;
    true)
      if ! grep -qs '^#define HAVE_SECURITY 1' "$repo/.venv/include/fastrtps/config.h"; then
        echo "env.sh: ROS_SECURITY_ENABLE=true is refused: the Fast DDS of this workspace (the PyPI wheels, $repo/.venv) is built without DDS-Security, so no node could be created (or, without a keystore under the default ROS_SECURITY_STRATEGY=Permissive, every node would run unsecured); unset it to run unsecured, or run on a ROS 2 install whose Fast DDS has security (docs/security.md)" >&2
        return 2
      fi ;;
    *)
      echo "env.sh: ROS_SECURITY_ENABLE='${ROS_SECURITY_ENABLE}' is not allowed (rcl would silently run unsecured); allowed: true, false or unset" >&2
      return 2 ;;
  esac

  # The activate script and colcon's setup.bash are not written for 'set -u'.
  local had_nounset=0
  case $- in *u*) had_nounset=1; set +u ;; esac
  VIRTUAL_ENV_DISABLE_PROMPT=${VIRTUAL_ENV_DISABLE_PROMPT:-}
  # shellcheck disable=SC1091
  . "$repo/.venv/bin/activate"
  # shellcheck disable=SC1091
  . "$repo/install/setup.bash"
  [ "$had_nounset" -eq 1 ] && set -u

  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-17}"
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  export GLIDER_DMPC_REPO="$repo"
  return 0
}
_glider_env_main
_glider_env_rc=$?
unset -f _glider_env_main
if [ "$_glider_env_rc" -ne 0 ]; then
  # shellcheck disable=SC2317
  return "$_glider_env_rc" 2>/dev/null || exit "$_glider_env_rc"
fi
unset _glider_env_rc
