"""Benchmark: wall time to step N gliders through a 25 h mission (9000 steps of 10 s).

Usage: python -m glider_plant.bench [--gliders 5 50 ...] [--steps 9000] [--repeats 3]
(wrapped by bringup_scripts/bench_plant.sh). Prints figures; asserts nothing.

Each run uses a fixed input (u0, heading 0, controller active), the default
stratification and a 'strong' preset current field (seed 1664), so the current
field is evaluated as in a real mission. The first, compiling call is excluded
and reported separately.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from glider_plant.dynamics import BuoyancyLossTable, GliderPlant
from glider_plant.parameters import GliderParameters


def build_plant(seed: int = 1664) -> GliderPlant:
    from ocean_env.current_field import preset_current_field
    from ocean_env.geometry import Domain
    from ocean_env.seawater import StratifiedSeawater

    params = GliderParameters.from_paper()
    field = preset_current_field("strong", np.random.default_rng(seed), Domain(), 25 * 3600.0)
    return GliderPlant(params, current=field, buoyancy=BuoyancyLossTable.from_seawater(params, StratifiedSeawater()))


def time_mission(plant: GliderPlant, n_gliders: int, steps: int) -> float:
    state = plant.initial_state(np.linspace(-3000.0, -2000.0, n_gliders), np.linspace(-800.0, 800.0, n_gliders),
                                np.zeros(n_gliders))
    command = plant.nominal_command(n_gliders)
    start = time.perf_counter()
    for _ in range(steps):
        state = plant.step(state, command).state
    elapsed = time.perf_counter() - start
    if not np.all(np.isfinite(state.x_m)):
        raise RuntimeError("benchmark produced non-finite states")
    return elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench_plant.sh", description=__doc__.split("\n\n")[1])
    parser.add_argument("--gliders", type=int, nargs="+", default=[1, 5, 10, 20, 50, 100])
    parser.add_argument("--steps", type=int, default=9000)
    parser.add_argument("--repeats", type=int, default=3)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    for name, values in (("--gliders", args.gliders), ("--steps", [args.steps]), ("--repeats", [args.repeats])):
        if any(v < 1 for v in values):
            print(f"bench_plant: {name} {values}: every value must be an integer >= 1", file=sys.stderr)
            return 2
    plant = build_plant()
    compile_start = time.perf_counter()
    time_mission(plant, 2, 1)
    print(f"first call (numba compile or cache load): {time.perf_counter() - compile_start:.2f} s")
    print(f"{'gliders':>8} {'best s':>8} {'median s':>9} {'us/step':>9} {'us/glider-step':>15}   (steps={args.steps})")
    for n in args.gliders:
        times = sorted(time_mission(plant, n, args.steps) for _ in range(args.repeats))
        best, median = times[0], times[len(times) // 2]
        print(f"{n:8d} {best:8.3f} {median:9.3f} {1e6 * best / args.steps:9.1f} {1e6 * best / args.steps / n:15.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
