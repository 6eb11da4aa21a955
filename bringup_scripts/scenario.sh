#!/usr/bin/env bash
# Scenario files: validate, show with defaults filled in, or locate the shipped ones.
set -euo pipefail
case "${1:-}" in
  ""|-h|--help)
    cat <<'EOF_USAGE'
Usage: bringup_scripts/scenario.sh validate FILE
       bringup_scripts/scenario.sh show FILE
       bringup_scripts/scenario.sh default-path [NAME]

  validate FILE        check a scenario file; prints a summary (exit 0) or
                       "scenario error: <field>: <problem> (value: ...); allowed: ..." (exit 2)
  show FILE            print the fully resolved scenario (every default filled in) as YAML
  default-path [NAME]  path of a shipped scenario: default, weak, moderate, strong, extreme
Writes nothing. Schema: docs/ocean_env.md.
EOF_USAGE
    [ -n "${1:-}" ] && exit 0 || exit 2 ;;
esac
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module scenario.sh ocean_env.scenario_cli "$@"
