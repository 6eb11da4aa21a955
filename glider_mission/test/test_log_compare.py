"""compare_with_engine: every common array, bit for bit, with the first differing index."""

import numpy as np

from glider_mission.log_compare import compare_with_engine


def _arrays(steps=5, n=3):
    rng = np.random.default_rng(4)
    return {"state/x_m": rng.normal(size=(steps + 1, n)), "state/y_m": rng.normal(size=(steps + 1, n)),
            "control/pitch_cmd_rad": rng.normal(size=(steps, n)), "control/mode": np.ones((steps, n), dtype=np.int8),
            "control/active": np.ones((steps, n), dtype=bool)}


def test_equal_logs_are_identical_and_dds_only_arrays_are_left_out():
    engine = _arrays()
    log = {k: v.copy() for k, v in engine.items()}
    log["sim/deadline_missed"] = np.ones(5, dtype=bool)
    log["control/dormant_substituted"] = np.ones((5, 3), dtype=bool)
    result = compare_with_engine(log, engine)
    assert result.identical and result.max_abs_difference == 0.0 and result.first_divergence() is None
    assert {a.name for a in result.arrays} == set(engine)


def test_one_ulp_is_found_with_its_place_and_the_earliest_array_is_named():
    engine = _arrays()
    log = {k: v.copy() for k, v in engine.items()}
    log["control/pitch_cmd_rad"][3, 1] = np.nextafter(log["control/pitch_cmd_rad"][3, 1], np.inf)
    log["state/y_m"][4, 2] += 0.25
    result = compare_with_engine(log, engine)
    assert not result.identical
    pitch = next(a for a in result.arrays if a.name == "control/pitch_cmd_rad")
    assert pitch.first_index == (3, 1) and 0.0 < pitch.max_abs_difference < 1e-15
    assert result.first_divergence().name == "control/pitch_cmd_rad"
    assert result.max_trajectory_difference_m == 0.25


def test_nan_where_nan_is_equal_signed_zeros_are_equal_shape_and_missing_arrays_are_not():
    engine = _arrays()
    engine["state/x_m"][0, 0] = np.nan
    engine["state/x_m"][1, 0] = 0.0
    log = {k: v.copy() for k, v in engine.items()}
    log["state/x_m"][1, 0] = -0.0
    assert compare_with_engine(log, engine).identical
    log["state/x_m"][2, 0] = np.nan
    assert compare_with_engine(log, engine).max_trajectory_difference_m == np.inf
    short = {k: v.copy() for k, v in engine.items()}
    short["state/y_m"] = short["state/y_m"][:-1]
    assert compare_with_engine(short, engine).max_trajectory_difference_m == np.inf
    extra = {k: v.copy() for k, v in engine.items()}
    extra["state/z_m"] = np.zeros((6, 3))
    result = compare_with_engine(extra, engine)
    assert result.missing_in_engine == ("state/z_m",) and not result.identical
    flags = {k: v.copy() for k, v in engine.items()}
    flags["control/mode"][2, 2] = 3
    assert compare_with_engine(flags, engine).first_divergence().first_index == (2, 2)
