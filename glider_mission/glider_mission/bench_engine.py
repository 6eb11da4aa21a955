"""Benchmark of the in-process engine against fleet size: the default scenario with N gliders.

Usage: bench_engine.sh [--gliders N ...] [--steps S] [--controller dmpc|mpc|adrc ...] [--repeats R]
[--json]. Prints figures (loop time per step and per glider-step, and the 25 h mission at that
rate); asserts nothing. Where the cost grows with N: docs/mission.md "Speed against fleet size".

The fleet variant (``fleet_scenario``) is the default scenario with ``formation.glider_count`` N,
the same V, a spacing that keeps a large fleet within the comms range (400 m up to 5 gliders as in
the default, 200 m up to 20, 60 m beyond: 100 gliders span 6 km of the 8 km range) and, where
it is needed, a domain widened to hold it with the default's own margins. Everything else (the
current field, the silent zone, the controller's parameters) is the default scenario's.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass

from glider_mission.cli import Parser, int_at_least
from glider_mission.run_inprocess import CONTROLLER_LABELS as CONTROLLERS
DEFAULT_GLIDERS = (5, 20, 100)
DEFAULT_STEPS = 300
MISSION_STEPS = 9000  # the default 25 h mission of 10 s steps


def fleet_spacing_m(glider_count: int) -> float:
    """Along- and cross-track spacing of the benchmark's V for ``glider_count`` gliders (m)."""
    if glider_count <= 5:
        return 400.0
    return 200.0 if glider_count <= 20 else 60.0


def fleet_mapping(base: dict, glider_count: int) -> dict:
    """The scenario mapping ``base`` (the default's) with ``glider_count`` gliders: a copy."""
    import copy

    mapping = copy.deepcopy(base)
    spacing = fleet_spacing_m(glider_count)
    ranks = math.ceil((glider_count - 1) / 2)
    mapping["formation"].update(glider_count=glider_count, along_track_spacing_m=spacing,
                                cross_track_spacing_m=spacing)
    # The default's margins around its V: 1200 m beside the outermost slots, 200 m behind the last rank.
    domain = mapping["domain"]
    half_width = ranks * spacing + 1200.0
    if half_width > float(domain["y_max_m"]) or -half_width < float(domain["y_min_m"]):
        domain.update(y_min_m=min(float(domain["y_min_m"]), -half_width), y_max_m=max(float(domain["y_max_m"]), half_width))
    tail_x_m = float(mapping["track"]["start_x_m"]) - ranks * spacing - 200.0
    if tail_x_m < float(domain["x_min_m"]):
        domain["x_min_m"] = tail_x_m
    return mapping


def fleet_scenario(glider_count: int, controller: str = "dmpc"):
    """The default scenario with ``glider_count`` gliders flown by ``controller`` (a validated Scenario)."""
    import yaml

    from glider_mission.engine import scenario_for_run
    from ocean_env.scenario import default_scenario_path, scenario_from_mapping

    with open(default_scenario_path("default"), encoding="utf-8") as f:
        base = yaml.safe_load(f)
    return scenario_for_run(scenario_from_mapping(fleet_mapping(base, glider_count)), controller)


@dataclass(frozen=True)
class EngineTiming:
    """One benchmark row: the loop of ``steps`` steps of ``gliders`` gliders, best of the repeats."""

    controller: str
    gliders: int
    steps: int
    loop_s: float         # best loop wall time of the repeats (s)
    loop_median_s: float  # median of the repeats (s)

    @property
    def ms_per_step(self) -> float:
        return 1e3 * self.loop_s / self.steps

    @property
    def ms_per_glider_step(self) -> float:
        return self.ms_per_step / self.gliders

    @property
    def mission_25h_s(self) -> float:
        """The default mission's 9000 steps at this rate (s)."""
        return self.ms_per_step * MISSION_STEPS / 1e3

    def to_json(self) -> dict:
        return {"controller": self.controller, "gliders": self.gliders, "steps": self.steps,
                "loop_s": self.loop_s, "loop_median_s": self.loop_median_s, "ms_per_step": self.ms_per_step,
                "ms_per_glider_step": self.ms_per_glider_step, "mission_25h_s": self.mission_25h_s}


def time_engine(controller: str, gliders: int, steps: int, repeats: int) -> EngineTiming:
    """Fly the first ``steps`` steps ``repeats`` times; the engine's own loop time (``MissionResult.wall_s``)."""
    from glider_mission.engine import run_mission

    scenario = fleet_scenario(gliders, controller)
    loops = sorted(run_mission(scenario, steps=steps).wall_s for _ in range(repeats))
    return EngineTiming(controller, gliders, steps, loops[0], loops[len(loops) // 2])


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="bench_engine.sh", description=__doc__.split("\n\n")[0],
               formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--gliders", type=int_at_least("--gliders", 1), nargs="+", default=list(DEFAULT_GLIDERS),
                   metavar="N", help=f"fleet sizes, 1..100 (default: {' '.join(map(str, DEFAULT_GLIDERS))})")
    p.add_argument("--steps", type=int_at_least("--steps", 1), default=DEFAULT_STEPS, metavar="S",
                   help=f"steps flown per run, <= {MISSION_STEPS} (default {DEFAULT_STEPS})")
    p.add_argument("--controller", choices=sorted(CONTROLLERS), nargs="+", default=["dmpc"],
                   help="controllers flying every glider (default: dmpc)")
    p.add_argument("--repeats", type=int_at_least("--repeats", 1), default=1, metavar="R",
                   help="runs per point; the best and the median are printed (default 1)")
    p.add_argument("--json", action="store_true", help="one JSON object on the last line of stdout")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    too_many = [n for n in args.gliders if n > 100]
    if too_many:
        sys.stderr.write(f"bench_engine.sh: --gliders {too_many[0]}: must be an integer in 1..100 "
                         "(formation.glider_count's range)\n")
        return 2
    if args.steps > MISSION_STEPS:
        sys.stderr.write(f"bench_engine.sh: --steps {args.steps}: must be <= the mission's {MISSION_STEPS} steps\n")
        return 2
    rows: list[EngineTiming] = []
    print(f"{'controller':>10} {'gliders':>8} {'steps':>6} {'loop s':>8} {'median s':>9} {'ms/step':>8} "
          f"{'ms/glider-step':>15} {'25 h at this rate, s':>21}", flush=True)
    start = time.perf_counter()
    for controller in args.controller:
        for n in args.gliders:
            row = time_engine(controller, n, args.steps, args.repeats)
            rows.append(row)
            print(f"{controller:>10} {n:8d} {row.steps:6d} {row.loop_s:8.2f} {row.loop_median_s:9.2f} "
                  f"{row.ms_per_step:8.2f} {row.ms_per_glider_step:15.3f} {row.mission_25h_s:21.1f}", flush=True)
    print(f"(loop time of the engine, best of {args.repeats}; whole benchmark {time.perf_counter() - start:.1f} s)")
    if args.json:
        print(json.dumps({"steps": args.steps, "repeats": args.repeats, "rows": [r.to_json() for r in rows]},
                         allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
