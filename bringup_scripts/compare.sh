#!/usr/bin/env bash
# The whole evaluation of issue 7 in one go: tuning of the baselines on the paper's grids,
# RUI sensitivity, comparison and ablation sweeps (Dask), summary, optional DDS check,
# report, and the wall time of the whole comparison. See --help and docs/evaluation.md.
set -euo pipefail
# shellcheck disable=SC1091
. "$(dirname "${BASH_SOURCE[0]}")/lib/exec_module.sh"
exec_module compare.sh glider_eval.compare_cli "$@"
