#!/usr/bin/env bash
# Runs every test of the project (pytest over tests/ and each package's test/),
# setting the workspace up first when needed.
set -euo pipefail

usage() {
  cat <<'EOF_USAGE'
Usage: bringup_scripts/test.sh [--no-setup] [--system] [PYTEST_ARGS...]

Runs bringup_scripts/setup.sh (quick when up to date), then pytest over tests/
and the packages' test/ folders, in a ROS_DOMAIN_ID of its own: the first free
one of 50..101, held with a lock for the whole run so that parallel runs on this
machine never cross-talk. Discovery is limited to this host (LOCALHOST).

Options:
  --no-setup     do not run setup.sh first (the workspace must be built)
  --system       run the long fault and reliability suite (tests marked `fault`,
                 docs/reliability.md) instead of the default run, which leaves it out;
                 installs nftables first when missing (as root with apt-get)
  --help         show this help
  PYTEST_ARGS    passed to pytest, e.g. -k dds or tests/test_msgs_dds.py

Exit status: pytest's (0 all passed, 1 failures, 5 no test collected, ...);
2 on a bad argument; 1 when setup fails or no domain is free.
EOF_USAGE
}

run_setup=1
marker_expr="not fault"
pytest_args=()
for arg in "$@"; do
  case "$arg" in
    --no-setup) run_setup=0 ;;
    --system) marker_expr="fault" ;;
    -h|--help) usage; exit 0 ;;
    *) pytest_args+=("$arg") ;;
  esac
done

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"

if [ "$run_setup" -eq 1 ]; then
  bringup_scripts/setup.sh
fi
# shellcheck disable=SC1091
. bringup_scripts/env.sh

if [ "$marker_expr" = "fault" ] && ! command -v nft >/dev/null 2>&1; then
  # The packet-loss tests drop datagrams with nftables inside their own network namespaces.
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "[test] installing nftables for the packet-loss tests (apt-get install nftables)"
    if ! { apt-get update -qq && apt-get install -y -qq nftables >/dev/null; }; then
      echo "test.sh: apt-get install nftables failed: the packet-loss tests will be reported as skipped" >&2
    fi
  else
    echo "test.sh: nftables (nft) not found and cannot be installed here (needs root and apt-get):" \
      "the packet-loss tests will be reported as skipped" >&2
  fi
fi

# One domain per run. The lock lives as long as this shell (and so pytest) does.
lock_dir="${TMPDIR:-/tmp}/glider-dmpc-ros-domains"
mkdir -p "$lock_dir"
domain=""
for candidate in $(seq 50 101); do
  exec {lock_fd}>"$lock_dir/$candidate.lock"
  if flock -n "$lock_fd"; then
    domain=$candidate
    break
  fi
  exec {lock_fd}>&-
done
if [ -z "$domain" ]; then
  echo "test.sh: no free ROS_DOMAIN_ID in 50..101 (locks in $lock_dir); too many parallel runs?" >&2
  exit 1
fi
export ROS_DOMAIN_ID="$domain"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
echo "[test] ROS_DOMAIN_ID=$ROS_DOMAIN_ID (locked for this run), discovery LOCALHOST"

set +e
# -P: keep the repository root off sys.path, or its package folders (glider_plant/ ...) would
# shadow the installed packages as namespace packages.
python -P -m pytest -m "$marker_expr" "${pytest_args[@]+"${pytest_args[@]}"}"
rc=$?
set -e
exit "$rc"
