"""Benchmark of the distributed system: one mission over DDS with the recorder on, then the same
mission in process, and the figures (bringup_scripts/bench_mission.sh).

    bench_mission.sh [SCENARIO] [--gliders N] [--steps N] [--executor events|single]
                     [--controller dmpc|mpc|adrc] [--seed N] [--gliders-per-process K]
                     [--out DIR] [--no-viz] [--json]

Prints the wall time from launch (the first node started) to bag closed (the recorder
exited), the start-up time (launch to step 0), the
steps, gliders, real-time factor, milliseconds per step, CPU seconds per node, the executor,
and the largest difference of every array of the simulator's log from the in-process engine's
(bit-identical runs give 0.0 everywhere). ``--json``: one object on the last line. Figures,
not assertions: the machines are shared (docs/ros.md, "Speed").

No rclpy here: the mission runs as ``python -m glider_mission.mission_launcher`` (what
run_mission.sh runs after its preflight) in a subprocess.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

from glider_mission.cli import Parser, int_at_least
from glider_ros.run_environment import EXECUTORS


def build_parser() -> Parser:
    p = Parser(prog="bench_mission.sh",
               description="Benchmark: one mission over DDS (recorder on) against the in-process engine.",
               epilog="Exit status: 0 measured (whatever the figures); 1 the mission failed; 2 bad argument or "
                      "scenario. The run directory is kept only with --out.")
    p.add_argument("scenario", nargs="?", default="default", metavar="SCENARIO",
                   help="scenario file or shipped name (default: default)")
    p.add_argument("--gliders", type=int_at_least("--gliders", 1), default=None,
                   help="number of gliders (default: the scenario's)")
    p.add_argument("--steps", type=int_at_least("--steps", 1), default=None,
                   help="steps to fly (default: the whole mission)")
    p.add_argument("--executor", choices=EXECUTORS, default="events", help="rclpy executor of the nodes (default events)")
    p.add_argument("--controller", choices=("dmpc", "mpc", "adrc"), default="dmpc", help="default dmpc")
    p.add_argument("--seed", type=int, default=None, help="seed (default: the scenario's)")
    p.add_argument("--gliders-per-process", type=int_at_least("--gliders-per-process", 1), default=1, metavar="K",
                   help="controllers per controller process (run_mission.sh's; default 1)")
    p.add_argument("--out", default=None, metavar="DIR", help="keep the run directory here (default: a temporary one)")
    p.add_argument("--no-viz", action="store_true",
                   help="fly without the viz node (run_mission.sh --no-viz), to measure what it costs")
    p.add_argument("--json", action="store_true", help="one JSON object on the last line of stdout")
    return p


def _launcher_command(args, out: pathlib.Path) -> list[str]:
    cmd = [sys.executable, "-m", "glider_mission.mission_launcher", args.scenario, "--controller", args.controller,
           "--executor", args.executor, "--out", str(out), "--json"]
    for flag, value in (("--gliders", args.gliders), ("--steps", args.steps), ("--seed", args.seed)):
        if value is not None:
            cmd += [flag, str(value)]
    if args.no_viz:
        cmd.append("--no-viz")
    if args.gliders_per_process != 1:
        cmd += ["--gliders-per-process", str(args.gliders_per_process)]
    return cmd


def measure(args, out: pathlib.Path) -> tuple[int, dict]:
    """Fly the mission over DDS, then in process; (exit status, figures)."""
    import numpy as np

    from glider_mission.engine import run_mission
    from glider_mission.log_compare import compare_with_engine
    from ocean_env.scenario import load_scenario

    start = time.monotonic()
    proc = subprocess.run(_launcher_command(args, out), stdout=subprocess.PIPE, stderr=None, text=True)
    command_wall_s = time.monotonic() - start
    if proc.returncode != 0:
        sys.stderr.write(f"bench_mission.sh: the mission failed (run_mission exit {proc.returncode}; logs in {out})\n")
        return (2 if proc.returncode == 2 else 1), {}
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    steps = int(summary["steps"])
    # The launcher's own clock: from starting the first node to the recorder's exit (bag closed),
    # without its Python start-up before and its indicators and bag summary after.
    wall_s = float(summary["wall_s"])
    with np.load(out / "simulator_log.npz") as data:
        sim_log = {k: data[k] for k in data.files}
    engine_start = time.monotonic()
    reference = run_mission(load_scenario(out / "scenario.yaml"), steps=steps)
    engine_wall_s = time.monotonic() - engine_start
    comparison = compare_with_engine(sim_log, reference.arrays)
    first = comparison.first_divergence()
    figures = {
        "wall_s": wall_s,
        "startup_s": summary.get("startup_s"),
        "lockstep_s": summary.get("lockstep_wall_s"),
        "steps": steps,
        "gliders": int(summary["gliders"]),
        "real_time_factor": steps * float(load_scenario(out / "scenario.yaml").mission.dt_s) / wall_s,
        "ms_per_step": 1000.0 * wall_s / steps,
        "executor": summary.get("executor", args.executor),
        "viz": not args.no_viz,
        "gliders_per_process": args.gliders_per_process,
        "cpu_s_per_node": summary.get("cpu_s_per_node", {}),
        "cpu_s_total": summary.get("cpu_s_total"),
        "max_trajectory_diff_m": comparison.max_trajectory_difference_m,
        "max_abs_difference_any_array": comparison.max_abs_difference,
        "identical_to_engine": comparison.identical,
        "first_divergence": None if first is None else {"array": first.name, "index": list(first.first_index)},
        "engine_wall_s": engine_wall_s,
        "command_wall_s": command_wall_s,
        "deadline_misses": summary.get("deadline_misses"),
        "bag_messages": summary.get("bag_messages"),
    }
    return 0, figures


def print_figures(f: dict) -> None:
    print(f"[bench_mission] {f['gliders']} gliders, {f['steps']} steps, executor {f['executor']}, "
          f"viz node {'on' if f['viz'] else 'off'}, {f['gliders_per_process']} glider(s) a controller process")
    print(f"  wall, launch to bag closed     {f['wall_s']:8.1f} s")
    startup = f["startup_s"]
    print(f"  start-up (launch to step 0)    {startup:8.1f} s" if startup is not None else
          "  start-up (launch to step 0)         n/a")
    print(f"  real-time factor               {f['real_time_factor']:8.0f}")
    print(f"  per step (whole wall / steps)  {f['ms_per_step']:8.2f} ms")
    print(f"  CPU, all nodes                 {f['cpu_s_total'] or 0.0:8.1f} s")
    for name, sec in sorted(f["cpu_s_per_node"].items(), key=lambda kv: -kv[1]):
        print(f"    {name:<28} {sec:8.1f} s")
    print(f"  largest trajectory difference  {f['max_trajectory_diff_m']:8.3g} m (any array: "
          f"{f['max_abs_difference_any_array']:.3g}; identical to the engine: {f['identical_to_engine']})")
    if f["first_divergence"] is not None:
        print(f"  first divergence               {f['first_divergence']['array']} at "
              f"{tuple(f['first_divergence']['index'])}")
    print(f"  deadline misses {f['deadline_misses']}; bag messages {f['bag_messages']}; "
          f"in-process engine {f['engine_wall_s']:.1f} s; the whole launcher command {f['command_wall_s']:.1f} s")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.out is not None:
        out = pathlib.Path(args.out)
        if out.exists() and any(out.iterdir()):
            sys.stderr.write(f"bench_mission.sh: --out {out}: not empty; allowed: a new or empty directory\n")
            return 2
        status, figures = measure(args, out)
    else:
        with tempfile.TemporaryDirectory(prefix="bench_mission-") as tmp:
            status, figures = measure(args, pathlib.Path(tmp) / "run")
    if status != 0:
        return status
    print_figures(figures)
    if args.json:
        print(json.dumps(figures, allow_nan=False))
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
