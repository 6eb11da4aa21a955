"""The plant's calibration, as a user should see it before trusting the plant.

Usage: python -m glider_plant.plant_check [--json] [--seed N]
(wrapped by bringup_scripts/plant_check.sh).

Prints the linearised Ad, Bd beside the paper's with the relative error per entry,
the steady glide, the depth-dependent buoyancy loss, the energy per hour cruising
and dormant, and the current speed range of each preset. With --json the same
figures follow as one JSON object on the last line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass

import numpy as np

from glider_plant import paper_model
from glider_plant.dynamics import BuoyancyLossTable, GliderPlant
from glider_plant.linearize import linearise
from glider_plant.parameters import GliderParameters

ENERGY_SIM_HOURS = 25.0
DEFAULT_SEED = 1664


@dataclass(frozen=True)
class GlideFigures:
    horizontal_speed_mps: float
    vertical_speed_mps: float
    glide_speed_mps: float
    glide_angle_deg: float
    force_balance_angle_deg: float


def steady_glide(params: GliderParameters, depth_m: float = 500.0, hold_s: float = 600.0) -> GlideFigures:
    """Speeds after gliding at u0 in still water with no buoyancy loss, mid-dive."""
    plant = GliderPlant(params, buoyancy=BuoyancyLossTable.none())
    state = plant.initial_state([0.0], [0.0], [0.0], depth_m=[depth_m])
    command = plant.nominal_command(1)
    for _ in range(int(hold_s / 10.0)):
        result = plant.step(state, command)
        state = result.state
    v = float(state.speed_mps[0])
    w = float(result.diagnostics.vertical_speed_mps[0])
    return GlideFigures(horizontal_speed_mps=v, vertical_speed_mps=w, glide_speed_mps=math.hypot(v, w),
                        glide_angle_deg=math.degrees(math.atan2(abs(w), v)),
                        force_balance_angle_deg=math.degrees(params.glide_angle_rad))


def energy_per_hour_kj(params: GliderParameters, buoyancy: BuoyancyLossTable, active: bool,
                       hours: float = ENERGY_SIM_HOURS) -> float:
    """Mean energy use over a glide of ``hours`` at u0 (full dive cycles to the dive depth)."""
    plant = GliderPlant(params, buoyancy=buoyancy)
    state = plant.initial_state([0.0], [0.0], [0.0])
    command = plant.nominal_command(1, active=active)
    for _ in range(int(hours * 360)):
        state = plant.step(state, command).state
    return float(state.energy_j[0]) / 1000.0 / hours


def gather(seed: int = DEFAULT_SEED) -> dict:
    """Every calibration figure, as a JSON-ready mapping."""
    from ocean_env.current_field import CURRENT_PRESET_BANDS, preset_current_field, sample_current_speeds
    from ocean_env.geometry import Domain
    from ocean_env.seawater import StratifiedSeawater

    params = GliderParameters.from_paper()
    lin = linearise(params)
    ad_err, bd_err = lin.heading_speed_max_rel_err
    glide = steady_glide(params)
    seawater = StratifiedSeawater()
    table = BuoyancyLossTable.from_seawater(params, seawater)
    domain = Domain()
    duration_s = 25 * 3600.0
    rng = np.random.default_rng(seed)
    current_range = {}
    current_max = {}
    for name in CURRENT_PRESET_BANDS:
        field = preset_current_field(name, rng, domain, duration_s, max_depth_m=params.dive_depth_m)
        speeds = sample_current_speeds(field, domain, duration_s, max_depth_m=params.dive_depth_m)
        current_range[name] = [float(np.percentile(speeds, 5.0)), float(np.percentile(speeds, 95.0))]
        current_max[name] = float(speeds.max())
    return {
        "ad_plant": lin.ad.tolist(), "bd_plant": lin.bd.tolist(),
        "ad_paper": paper_model.AD_PRINTED.tolist(), "bd_paper": paper_model.BD_PRINTED.tolist(),
        "ad_rel_err": np.where(np.isnan(lin.ad_rel_err), None, lin.ad_rel_err).tolist(),
        "bd_rel_err": np.where(np.isnan(lin.bd_rel_err), None, lin.bd_rel_err).tolist(),
        "ad_heading_speed_max_rel_err": ad_err,
        "bd_heading_speed_max_rel_err": bd_err,
        "glide_speed_mps": glide.glide_speed_mps,
        "horizontal_speed_mps": glide.horizontal_speed_mps,
        "vertical_speed_mps": glide.vertical_speed_mps,
        "glide_angle_deg": glide.glide_angle_deg,
        "force_balance_glide_angle_deg": glide.force_balance_angle_deg,
        "buoyancy_loss_ml": {"500": float(table.loss_at(np.array(500.0))),
                             "1000": float(table.loss_at(np.array(1000.0)))},
        "energy_kj_per_h": {"cruise": energy_per_hour_kj(params, table, active=True),
                            "dormant": energy_per_hour_kj(params, table, active=False)},
        "current_speed_mps": current_range,
        "current_speed_max_mps": current_max,
        "current_bands_mps": {k: [b.min_mps, b.max_mps] for k, b in CURRENT_PRESET_BANDS.items()},
        "seed": seed,
    }


def _matrix_table(title: str, plant: list, paper: list, err: list, columns: list[str]) -> list[str]:
    rows = ["x", "y", "psi", "v"]
    lines = [title, "  row  " + "".join(f"{c:>28}" for c in columns)]
    for r, (prow, qrow, erow) in enumerate(zip(plant, paper, err)):
        cells = []
        for a, b, e in zip(prow, qrow, erow):
            rel = "   -  " if e is None else f"{100 * e:5.1f}%"
            cells.append(f"{a:9.4f} vs {b:7.3f} ({rel})")
        lines.append(f"  {rows[r]:4} " + "".join(f"{c:>28}" for c in cells))
    return lines


def report(figures: dict) -> str:
    f = figures
    lines = ["Glider plant calibration (plant vs the paper)", ""]
    lines += _matrix_table("Ad (one 10 s step; plant vs printed, relative error)", f["ad_plant"], f["ad_paper"],
                           f["ad_rel_err"], ["x", "y", "psi", "v"])
    lines += _matrix_table("Bd (per rad of pitch, per litre of trim)", f["bd_plant"], f["bd_paper"],
                           f["bd_rel_err"], ["theta", "dB"])
    lines += [
        f"  heading and speed rows: max relative error Ad {100 * f['ad_heading_speed_max_rel_err']:.3f} %, "
        f"Bd {100 * f['bd_heading_speed_max_rel_err']:.3f} % (target < 5 %)",
        "  position rows follow from the kinematics x' = v cos psi, y' = v sin psi and differ from the printed ones",
        "",
        "Steady glide at u0 = [3 deg, 20 mL], still water, no buoyancy loss",
        f"  horizontal speed {f['horizontal_speed_mps']:.4f} m/s (paper v0 = 0.35), vertical "
        f"{f['vertical_speed_mps']:.4f} m/s, along the path {f['glide_speed_mps']:.4f} m/s",
        f"  glide angle {f['glide_angle_deg']:.2f} deg (force balance atan(K_D/K_L) = "
        f"{f['force_balance_glide_angle_deg']:.2f} deg)",
        "",
        "Depth-dependent buoyancy loss (default stratification; positive = heavier)",
        f"  500 m: {f['buoyancy_loss_ml']['500']:.1f} mL   1000 m: {f['buoyancy_loss_ml']['1000']:.1f} mL",
        "",
        f"Energy over {ENERGY_SIM_HOURS:g} h at u0, dives to 1000 m (paper: 4.5-5 cruising, 2.5-3 dormant)",
        f"  cruising {f['energy_kj_per_h']['cruise']:.2f} kJ/h   dormant {f['energy_kj_per_h']['dormant']:.2f} kJ/h",
        "",
        f"Current speed per preset (one realisation, seed {f['seed']}; 5th-95th percentile over the domain,"
        " 0-1000 m, 25 h; max)",
    ]
    for name, (lo, hi) in f["current_speed_mps"].items():
        band = f["current_bands_mps"][name]
        lines.append(f"  {name:9} {lo:.3f}-{hi:.3f} m/s (band {band[0]:.2f}-{band[1]:.2f}), "
                     f"max {f['current_speed_max_mps'][name]:.3f} m/s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="plant_check.sh", description=__doc__.split("\n\n")[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="also print every figure as one JSON object, last line")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED,
                        help=f"seed of the preset current realisations (default {DEFAULT_SEED})")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on bad arguments, 0 on --help
        return int(exc.code or 0)
    if args.seed < 0:
        print(f"plant_check: --seed {args.seed}: must be an integer >= 0", file=sys.stderr)
        return 2
    figures = gather(args.seed)
    print(report(figures))
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
