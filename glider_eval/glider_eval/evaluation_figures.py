"""The evaluation's figures for docs/results.md (issue 21; core: no rclpy).

:func:`write_evaluation_figures` draws, from a compare.sh results directory, the PNGs that
docs/results.md embeds (:data:`EVALUATION_FIGURES`): the default scenario's trajectories per
controller (paper Figure 8), formation error and lateral / longitudinal distance over time
for the three controllers (Figure 9), the DMPC's leader switches, the RUI sensitivity heat
map (Figure 5, when the sweep has a sensitivity study) and one paired-difference plot per
preset (``glider_eval.paired``). Each file is at most ``MAX_PNG_BYTES``: a larger rendering
is redrawn at a lower resolution. Written into a temporary sibling and renamed into place,
so a failure leaves the old figures as they were.
"""

from __future__ import annotations

import dataclasses
import io
import os
import pathlib
import shutil
import tempfile
from collections.abc import Mapping

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from glider_eval import figures as figs
from glider_eval import paired

MAX_PNG_BYTES = 300 * 1024
_DPIS = (100, 80, 64, 50)

#: File stems and what each shows (docs/results.md's captions start from these).
EVALUATION_FIGURES = {
    "trajectories_<controller>": "default scenario: the formation's XY paths through the silent zone (Figure 8)",
    "over_time_default": "default scenario: formation error, lateral and longitudinal distance from the leader "
                         "over time, the three controllers (Figure 9)",
    "leader_switches_default": "default scenario, DMPC: the leader over time and every glider's mode",
    "sensitivity": "RUI sensitivity over w_e x Psi_th (Figure 5)",
    "paired_<preset>": "per-seed relative differences DMPC - baseline with the median's bootstrap 95 % interval",
}


def png_at_most(fig: Figure, limit_bytes: int = MAX_PNG_BYTES) -> bytes:
    """The figure as PNG, at the highest of ``_DPIS`` whose file is at most ``limit_bytes``.

    Raises
    ------
    ValueError
        Not even the lowest resolution fits.
    """
    FigureCanvasAgg(fig)
    for dpi in _DPIS:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        data = buf.getvalue()
        if len(data) <= limit_bytes:
            return data
    raise ValueError(f"figure {fig.get_suptitle() or '?'}: {len(data)} bytes at {_DPIS[-1]} dpi; allowed at most "
                     f"{limit_bytes}")


def _record_run(root: pathlib.Path, row):
    from glider_eval.report import read_record_run

    return read_record_run(root / row.record)


def write_evaluation_figures(results_dir: str | os.PathLike, out_dir: str | os.PathLike,
                             analysis: paired.PairedAnalysis | None = None) -> dict[str, int]:
    """Draw every figure the results allow into ``out_dir`` (replacing its PNGs of these names).

    Returns
    -------
    dict of str to int
        File name -> size in bytes, of what was written.
    """
    from glider_eval.aggregate import load_results
    from glider_eval.report import sensitivity_point

    root = pathlib.Path(results_dir)
    rows = load_results(root)
    analysis = analysis if analysis is not None else paired.paired_statistics(rows)
    pngs: dict[str, bytes] = {}
    default = {}
    for controller in ("enhanced_dmpc", "conventional_mpc", "adrc"):
        mine = [r for r in rows if r.study == "comparison" and r.controller == controller and r.scenario == "default"
                and r.status == "ok" and r.record]
        mine.sort(key=lambda r: (r.variant != "tuned", r.variant, r.seed))
        if mine:
            default[controller] = (mine[0], _record_run(root, mine[0]))
    for controller, (row, run) in default.items():
        name = figs.CONTROLLER_LABELS[controller] + ("" if controller == "enhanced_dmpc" else f" ({row.variant})")
        pngs[f"trajectories_{controller}.png"] = png_at_most(figs.trajectories_figure(
            run.series(), run.scenario, f"{name}: default scenario, seed {row.seed}"))
    if default:
        series = {(figs.CONTROLLER_LABELS[c] + ("" if c == "enhanced_dmpc" else f" ({row.variant})")): run.series()
                  for c, (row, run) in default.items()}
        pngs["over_time_default.png"] = png_at_most(figs.over_time_figure(series, "Default scenario"))
    if "enhanced_dmpc" in default:
        row, run = default["enhanced_dmpc"]
        pngs["leader_switches_default.png"] = png_at_most(figs.leader_timeline_figure(
            run.series(), f"DMPC, default scenario, seed {row.seed}: leader and controller modes"))
    points = [p for p in (sensitivity_point(_row_mapping(r)) for r in rows if r.study == "sensitivity" and
                          r.status == "ok") if p is not None]
    if points:
        seeds = len({r.seed for r in rows if r.study == "sensitivity"})
        pngs["sensitivity.png"] = png_at_most(figs.sensitivity_figure(
            points, f"RUI sensitivity ({len(points)} runs, {seeds} seed(s) a point; mean of each point)"))
    for group in sorted({s.group for s in analysis.stats if s.study == "comparison" and s.n >= 2},
                        key=paired._group_order):
        pngs[f"paired_{group}.png"] = png_at_most(figs.paired_figure(analysis, group))
    for group in sorted({s.group for s in analysis.stats if s.study == "ablation" and s.n >= 2},
                        key=paired._group_order):
        pngs[f"paired_ablation_{group}.png"] = png_at_most(figs.paired_figure(analysis, group, "ablation"))
    return _write_into(pathlib.Path(out_dir), pngs)


def _row_mapping(row) -> Mapping:
    return dataclasses.asdict(row)


def _write_into(out: pathlib.Path, pngs: Mapping[str, bytes]) -> dict[str, int]:
    out.mkdir(parents=True, exist_ok=True)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix=".figures-", dir=out))
    try:
        for name, data in pngs.items():
            (tmp / name).write_bytes(data)
        for name in pngs:
            os.replace(tmp / name, out / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return {name: len(data) for name, data in pngs.items()}
