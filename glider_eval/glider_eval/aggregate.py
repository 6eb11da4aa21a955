"""Reading and summarising a sweep's results.csv (issue 7; layout in docs/evaluation.md).

``load_results(results_dir)`` gives typed rows (:class:`ResultRow`); ``summarise(rows, by)``
groups them and gives, per group and indicator, the number of runs, how many have the
indicator defined, the mean, the sample standard deviation and the 95 % confidence
interval of the mean (Student t with n - 1 degrees of freedom). Undefined values (a run
that never reconfigured has no reconfiguration time; a run that is not 'ok' has no
indicator at all) are counted in ``n_undefined`` and left out of the statistics: never
averaged as 0. The paper's Table 4 value is given beside each Table 4 indicator.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
from dataclasses import dataclass
from typing import Iterable, Sequence

from glider_eval.results import RESULTS_FILE, ResultRow, parse_row, read_plan, read_results_raw, write_csv

#: Indicators summarised by default (results.csv columns).
SUMMARY_INDICATORS = ("reconfiguration_time_h", "max_relative_deflection_m", "lateral_distance_std_m",
                      "average_energy_kj", "leader_switches", "mode_switches", "reconfigured", "wall_s")
SUMMARY_BY = ("study", "controller", "variant", "preset")
SUMMARY_FILE = "summary.csv"
SUMMARY_COLUMNS = ("study", "controller", "variant", "preset", "indicator", "n_runs", "n", "n_undefined", "n_not_ok",
                   "mean", "std", "ci95_low", "ci95_high", "min", "max", "paper")


def load_results(results_dir: str | os.PathLike, current_only: bool = True) -> list[ResultRow]:
    """The rows of RESULTS_DIR/results.csv, typed, in file order (empty when there is none).

    Parameters
    ----------
    results_dir : path
    current_only : bool
        When RESULTS_DIR/plan.json exists (compare.sh writes it), only the rows of its plan:
        rows of earlier plans (superseded tuned gains, other seeds) stay in results.csv but
        are not summarised. False: every row.
    """
    rows = [parse_row(raw) for raw in read_results_raw(pathlib.Path(results_dir) / RESULTS_FILE)]
    plan = read_plan(results_dir) if current_only else None
    if plan is None:
        return rows
    current = {run_id for ids in plan.values() for run_id in ids}
    return [r for r in rows if r.run_id in current]


def t_quantile_975(dof: int) -> float:
    """The 0.975 quantile of Student's t with ``dof`` >= 1 degrees of freedom."""
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))


@dataclass(frozen=True)
class Summary:
    """Statistics of one indicator over one group of runs.

    Attributes
    ----------
    key : tuple of str
        The group's values of the ``by`` columns.
    indicator : str
    n_runs : int
        Runs in the group (any status).
    n : int
        Runs with the indicator defined (status ok, value not empty).
    n_undefined : int
        ok runs without a value (e.g. never reconfigured: no reconfiguration time).
    n_not_ok : int
        Runs invalid or failed.
    mean, std : float or None
        Mean and sample standard deviation (ddof = 1; None for n < 2) of the defined values.
    ci95_low, ci95_high : float or None
        mean -/+ t(0.975, n - 1) std / sqrt(n); None for n < 2.
    minimum, maximum : float or None
    paper : float or None
        The paper's Table 4 value for the controller (Table 4 indicators only).
    """

    key: tuple
    indicator: str
    n_runs: int
    n: int
    n_undefined: int
    n_not_ok: int
    mean: float | None
    std: float | None
    ci95_low: float | None
    ci95_high: float | None
    minimum: float | None
    maximum: float | None
    paper: float | None


def describe(values: Sequence[float]) -> tuple[float | None, float | None, float | None, float | None]:
    """(mean, sample std, ci95_low, ci95_high) of ``values``; None where undefined (n = 0, or n < 2)."""
    n = len(values)
    if n == 0:
        return None, None, None, None
    mean = math.fsum(values) / n
    if n < 2:
        return mean, None, None, None
    std = math.sqrt(math.fsum((v - mean) ** 2 for v in values) / (n - 1))
    half = t_quantile_975(n - 1) * std / math.sqrt(n)
    return mean, std, mean - half, mean + half


def summarise(rows: Iterable[ResultRow], by: Sequence[str] = SUMMARY_BY,
              indicators: Sequence[str] = SUMMARY_INDICATORS) -> list[Summary]:
    """Group ``rows`` by the ``by`` columns and describe every indicator per group.

    Booleans (``reconfigured``) count as 0/1, so their mean is the fraction of runs.
    Groups come in order of first appearance; indicators in the given order.
    """
    from glider_metrics.metrics import PAPER_TABLE4

    groups: dict[tuple, list[ResultRow]] = {}
    for row in rows:
        groups.setdefault(tuple(getattr(row, c) for c in by), []).append(row)
    out = []
    for key, members in groups.items():
        for name in indicators:
            ok = [r for r in members if r.status == "ok"]
            values = [float(getattr(r, name)) for r in ok if getattr(r, name) is not None]
            mean, std, low, high = describe(values)
            controllers = {r.controller for r in members}
            paper = None
            if len(controllers) == 1:
                ref = PAPER_TABLE4.get(next(iter(controllers)))
                paper = getattr(ref, name, None) if ref is not None else None
            out.append(Summary(key=key, indicator=name, n_runs=len(members), n=len(values),
                               n_undefined=len(ok) - len(values), n_not_ok=len(members) - len(ok), mean=mean,
                               std=std, ci95_low=low, ci95_high=high, minimum=min(values) if values else None,
                               maximum=max(values) if values else None,
                               paper=None if paper is None else float(paper)))
    return out


def write_summary(results_dir: str | os.PathLike, summaries: Sequence[Summary] | None = None,
                  by: Sequence[str] = SUMMARY_BY) -> pathlib.Path:
    """Write RESULTS_DIR/summary.csv (``SUMMARY_COLUMNS``; by study, controller, variant, preset)."""
    root = pathlib.Path(results_dir)
    if summaries is None:
        summaries = summarise(load_results(root), by=by)
    rows = []
    for s in summaries:
        row = dict(zip(by, s.key))
        row.update({k: v for k, v in dataclasses.asdict(s).items() if k != "key"})
        row["min"], row["max"] = row.pop("minimum"), row.pop("maximum")
        rows.append(row)
    path = root / SUMMARY_FILE
    write_csv(path, tuple(by) + SUMMARY_COLUMNS[len(SUMMARY_BY):], rows)
    return path
