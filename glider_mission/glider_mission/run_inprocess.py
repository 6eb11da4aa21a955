"""Command line of bringup_scripts/run_inprocess.sh: one whole mission in one process.

Prints a progress bar (stderr), the four Table 4 indicators beside the paper's values
for the controller, and with --json one JSON object on the last line of stdout.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

from glider_mission.cli import Parser, int_at_least, resolve_scenario

USAGE_EPILOG = """\
SCENARIO is a scenario YAML file or the name of a shipped scenario (default, weak,
moderate, strong, extreme; `bringup_scripts/scenario.sh default-path NAME`).
Exit status: 0 done; 2 bad argument or bad scenario file; 1 the run failed.
"""

CONTROLLER_LABELS = {"dmpc": "enhanced_dmpc", "mpc": "conventional_mpc", "adrc": "adrc"}


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="run_inprocess.sh", description=__doc__.split("\n\n")[0], epilog=USAGE_EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", nargs="?", default="default", metavar="SCENARIO",
                   help="scenario file or shipped name (default: default)")
    p.add_argument("--controller", choices=sorted(CONTROLLER_LABELS), default=None,
                   help="controller flying every glider (default: the scenario's controller.type)")
    p.add_argument("--seed", type=int_at_least("--seed", 0), default=None,
                   help="seed of the run (current preset draw, comms loss); default: the scenario's")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="record directory (default: runs/inprocess/<scenario>-<controller>-seed<seed>)")
    p.add_argument("--steps", type=int_at_least("--steps", 1), default=None,
                   help="fly only the first N steps (default: the whole mission)")
    p.add_argument("--json", action="store_true", help="one JSON object on the last line of stdout")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    from ocean_env.scenario import ScenarioError

    try:
        base = resolve_scenario(args.scenario)
    except ScenarioError as err:
        sys.stderr.write(f"run_inprocess.sh: scenario error: {err}\n")
        return 2
    from glider_mission.engine import ProgressBar, run_mission, scenario_for_run
    from glider_metrics.metrics import PAPER_TABLE4, indicators
    from glider_metrics.series import series_from_arrays
    from glider_mission.record import RecordError, write_record

    try:
        scenario = scenario_for_run(base, args.controller, args.seed)
    except (ScenarioError, ValueError) as err:
        sys.stderr.write(f"run_inprocess.sh: {err}\n")
        return 2
    controller = scenario.controller.type
    steps = args.steps
    if steps is not None and steps > scenario.mission.step_count():
        sys.stderr.write(f"run_inprocess.sh: --steps {steps}: must be <= the mission's "
                         f"{scenario.mission.step_count()} steps\n")
        return 2
    out = pathlib.Path(args.out) if args.out else pathlib.Path("runs", "inprocess",
                                                               f"{scenario.name}-{controller}-seed{scenario.seed}")
    if out.exists() and not out.is_dir():
        sys.stderr.write(f"run_inprocess.sh: --out {out}: exists and is not a directory\n")
        return 2
    progress = None if args.no_progress else ProgressBar(f"{scenario.name} {controller} seed {scenario.seed}")
    start = time.perf_counter()
    result = run_mission(scenario, steps=steps, progress=progress)
    series = series_from_arrays(result.arrays, scenario)
    ind = indicators(series)
    ind_json = ind.to_json_dict()
    paper = PAPER_TABLE4.get(controller)
    wall_total = time.perf_counter() - start
    from ocean_env.scenario import dump_scenario

    manifest = {"scenario": result.scenario_mapping, "scenario_yaml": dump_scenario(scenario),
                "seed": result.seed, "controller": controller,
                "gliders": scenario.formation.glider_count, "steps": int(result.arrays["control/mode"].shape[0]),
                "dt_s": scenario.mission.dt_s, "indicators": ind_json,
                "wall_s": {"loop": result.wall_s, "total_before_write": wall_total}}
    try:
        path = write_record(out, result.arrays, result.comms_events, result.evaluations, manifest)
    except (RecordError, OSError) as err:
        sys.stderr.write(f"run_inprocess.sh: cannot write the record: {err}\n")
        return 1
    wall_total = time.perf_counter() - start
    print(f"mission {scenario.name}, controller {controller}, seed {scenario.seed}, "
          f"{scenario.formation.glider_count} gliders, {manifest['steps']} steps of {scenario.mission.dt_s:g} s; "
          f"wall {result.wall_s:.2f} s (loop)")
    print_indicator_table(ind_json, paper)
    print(f"record: {path}")
    if args.json:
        print(json.dumps({"controller": controller, "seed": result.seed, "gliders": scenario.formation.glider_count,
                          "steps": manifest["steps"], "wall_s": wall_total, "loop_wall_s": result.wall_s,
                          "record": str(path), "digest": _digest(path), "indicators": ind_json},
                         allow_nan=False))
    return 0


def print_indicator_table(ind_json: dict, paper) -> None:
    """The four Table 4 indicators of a run beside the paper's values for its controller."""
    rows = (("reconfiguration time / h", "reconfiguration_time_h"),
            ("maximum relative deflection / m", "max_relative_deflection_m"),
            ("std of lateral distance / m", "lateral_distance_std_m"),
            ("average energy / kJ", "average_energy_kj"))
    print(f"{'indicator':34s} {'this run':>12s} {'paper (Table 4)':>16s}")
    for label, key in rows:
        value = ind_json.get(key)
        ref = getattr(paper, key, None) if paper is not None else None
        shown = "n/a" if value is None else f"{value:.1f}"
        print(f"{label:34s} {shown:>12s} {('' if ref is None else f'{ref:.1f}'):>16s}")


def _digest(path: pathlib.Path) -> str:
    return json.loads((path / "record.json").read_text(encoding="utf-8"))["digest"]


if __name__ == "__main__":
    sys.exit(main())
