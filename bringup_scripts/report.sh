#!/usr/bin/env bash
# A self-contained HTML report (tables, figures as data URIs, scenario, versions) of a bag,
# a run record or a sweep's results directory:
#   report.sh PATH [--out DIR] [--json]     see --help.
# Exit status: 0 done; 2 bad argument or PATH not a bag/record/results dir; 3 damaged input; 1 write failed.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module report.sh glider_eval.report_cli "$@"
