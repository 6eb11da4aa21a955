"""bringup_scripts/plant_check.sh as a user runs it: every calibration figure within its band."""

from __future__ import annotations

import json
import math
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = REPO / "bringup_scripts" / "plant_check.sh"


@pytest.fixture(scope="module")
def figures():
    result = subprocess.run(["bash", str(SCRIPT), "--json"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert "Ad (one 10 s step" in result.stdout and "Energy over" in result.stdout
    return json.loads(lines[-1])


def test_required_keys(figures):
    for key in ("ad_heading_speed_max_rel_err", "bd_heading_speed_max_rel_err", "glide_speed_mps",
                "glide_angle_deg", "buoyancy_loss_ml", "energy_kj_per_h", "current_speed_mps"):
        assert key in figures, key
    assert set(figures["buoyancy_loss_ml"]) == {"500", "1000"}
    assert set(figures["energy_kj_per_h"]) == {"cruise", "dormant"}
    assert set(figures["current_speed_mps"]) == {"weak", "moderate", "strong", "extreme"}


def test_figures_within_their_bands(figures):
    assert figures["ad_heading_speed_max_rel_err"] < 0.05
    assert figures["bd_heading_speed_max_rel_err"] < 0.05
    assert figures["horizontal_speed_mps"] == pytest.approx(0.35, rel=0.01)
    # Along the glide path: v0 / cos(atan(K_D / K_L)).
    assert figures["glide_speed_mps"] == pytest.approx(0.35 / math.cos(math.atan(0.042 / 0.087)), rel=0.01)
    assert figures["glide_angle_deg"] == pytest.approx(math.degrees(math.atan(0.042 / 0.087)), abs=0.1)
    assert 20.0 <= figures["buoyancy_loss_ml"]["500"] <= 60.0
    assert 60.0 <= figures["buoyancy_loss_ml"]["1000"] <= 110.0
    assert 4.5 <= figures["energy_kj_per_h"]["cruise"] <= 5.0
    assert 2.5 <= figures["energy_kj_per_h"]["dormant"] <= 3.0
    bands = {"weak": (0.06, 0.15), "moderate": (0.15, 0.30), "strong": (0.30, 0.44), "extreme": (0.55, 0.80)}
    for name, (lo, hi) in bands.items():
        p5, p95 = figures["current_speed_mps"][name]
        assert lo <= p5 <= p95 <= hi, (name, p5, p95)
    # The extreme preset violates reachability |Vc| > |Vr| = 0.35 m/s somewhere.
    assert figures["current_speed_max_mps"]["extreme"] > 0.35


@pytest.mark.parametrize("args", [["--bogus"], ["--seed", "-3"], ["--seed", "abc"]])
def test_bad_arguments_exit_2(args):
    result = subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert result.stdout == ""


def test_help_exits_0():
    result = subprocess.run(["bash", str(SCRIPT), "--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0 and result.stdout.startswith("Usage:")
