"""LeaderConfig validation and scenario reading, the authority switch (Eq. 48, Sec. 4.4),
and the 1:1 mapping of the core types onto glider_msgs' leader messages."""

from __future__ import annotations

import math
import pathlib
import re
from types import SimpleNamespace

import numpy as np
import pytest

from glider_leader.election import AuthoritySwitch, CandidateScore, LeaderConfig, Trigger

REPO = pathlib.Path(__file__).resolve().parents[2]
MSG_DIR = REPO / "glider_msgs" / "msg"


# ---------------------------------------------------------------- configuration


def test_defaults_are_the_paper_and_project_values():
    c = LeaderConfig()
    assert (c.w_energy, c.w_position, c.w_comm) == (0.4, 0.35, 0.25)
    assert (c.energy_threshold, c.position_threshold, c.sigma_p_m, c.switch_rate_per_s) == (0.3, 0.6, 500.0, 0.15)
    assert (c.evaluation_period_s, c.switch_margin, c.min_tenure_s) == (3600.0, 0.05, 3600.0)
    assert (c.comm_window_s, c.comm_recency_time_s, c.report_timeout_s, c.dt_s) == (3600.0, 600.0, 1800.0, 10.0)


def test_alpha_is_exp_minus_1_5():
    # Section 4.4: alpha = exp(-k Ts) = exp(-0.15 * 10) = exp(-1.5) = 0.22313.
    assert LeaderConfig().alpha == pytest.approx(0.2231, abs=5e-5)
    assert LeaderConfig().alpha == pytest.approx(0.22313016, rel=1e-8)
    assert LeaderConfig(dt_s=20.0).alpha == pytest.approx(math.exp(-3.0), rel=1e-12)


def test_durations_in_steps():
    c = LeaderConfig()
    # 3600 s / 10 s = 360 exactly (no float drift to 361); 1800 s / 10 s = 180; 600 s / 10 s = 60.
    assert c.evaluation_period_steps == 360
    assert c.min_tenure_steps == 360
    assert c.report_timeout_steps == 180
    assert c.comm_window_steps == 360
    assert c.comm_recency_time_steps == 60.0
    # Rounding: a period of 3605 s needs 361 whole steps; a timeout of 1805 s still allows only 180 (1810 > 1805).
    odd = LeaderConfig(evaluation_period_s=3605.0, report_timeout_s=1805.0, min_tenure_s=0.0)
    assert (odd.evaluation_period_steps, odd.report_timeout_steps, odd.min_tenure_steps) == (361, 180, 0)
    # A period shorter than a step still means one evaluation per step at most.
    assert LeaderConfig(evaluation_period_s=1.0).evaluation_period_steps == 1
    history = c.new_link_history(5)
    assert (history.n_gliders, history.window_steps, history.recency_time_steps) == (5, 360, 60.0)


@pytest.mark.parametrize("field, value, allowed", [
    ("w_energy", 1.2, "[0, 1]"),
    ("w_position", -0.1, "[0, 1]"),
    ("energy_threshold", 1.5, "[0, 1]"),
    ("position_threshold", -0.01, "[0, 1]"),
    ("switch_margin", 2.0, "[0, 1]"),
    ("sigma_p_m", 0.0, "> 0"),
    ("sigma_p_m", -300.0, "> 0"),
    ("switch_rate_per_s", 0.0, "> 0"),
    ("evaluation_period_s", 0.0, "> 0"),
    ("comm_window_s", -1.0, "> 0"),
    ("comm_recency_time_s", 0.0, "> 0"),
    ("report_timeout_s", 0.0, "> 0"),
    ("dt_s", 0.0, "> 0"),
    ("min_tenure_s", -1.0, ">= 0"),
    ("sigma_p_m", float("nan"), "finite"),
    ("dt_s", float("inf"), "finite"),
    ("switch_margin", True, "finite number"),
    ("sigma_p_m", "500", "finite number"),
])
def test_config_errors_name_field_value_and_range(field, value, allowed):
    with pytest.raises(ValueError) as err:
        LeaderConfig(**{field: value})
    text = str(err.value)
    assert f"LeaderConfig.{field}" in text
    assert repr(value) in text
    assert allowed in text


def test_weights_must_sum_to_one():
    with pytest.raises(ValueError) as err:
        LeaderConfig(w_energy=0.4, w_position=0.35, w_comm=0.3)
    text = str(err.value)
    assert "LeaderConfig.w_comm" in text and "0.3" in text and "must be 1" in text and "1.05" in text
    # Other splits summing to 1 are accepted (the paper's grid: w1 0.2-0.6, w2 0.2-0.5, w3 0.1-0.4).
    assert LeaderConfig(w_energy=0.2, w_position=0.4, w_comm=0.4).w_comm == 0.4


def test_config_is_frozen_and_stores_floats():
    c = LeaderConfig(sigma_p_m=300, dt_s=10)
    assert isinstance(c.sigma_p_m, float) and isinstance(c.dt_s, float)
    with pytest.raises(Exception):
        c.sigma_p_m = 400.0  # type: ignore[misc]


def test_from_scenario_reads_leader_params_and_dt():
    from ocean_env.scenario import scenario_from_mapping

    scenario = scenario_from_mapping({
        "name": "leader_test", "seed": 3, "mission": {"dt_s": 20.0, "duration_s": 7200.0},
        "controller": {"leader": {"sigma_p_m": 650.0, "switch_margin": 0.1, "report_timeout_s": 900.0,
                                  "w_energy": 0.5, "w_position": 0.3, "w_comm": 0.2}}})
    c = LeaderConfig.from_scenario(scenario)
    assert c.dt_s == 20.0
    assert (c.sigma_p_m, c.switch_margin, c.report_timeout_s) == (650.0, 0.1, 900.0)
    assert (c.w_energy, c.w_position, c.w_comm) == (0.5, 0.3, 0.2)
    assert c.alpha == pytest.approx(math.exp(-0.15 * 20.0))


def test_from_scenario_without_the_newer_fields_takes_defaults():
    # An older LeaderParams with only the paper's seven fields.
    leader = SimpleNamespace(w_energy=0.4, w_position=0.35, w_comm=0.25, energy_threshold=0.25,
                             position_threshold=0.5, sigma_p_m=400.0, switch_rate_per_s=0.1)
    scenario = SimpleNamespace(controller=SimpleNamespace(leader=leader), mission=SimpleNamespace(dt_s=10.0))
    c = LeaderConfig.from_scenario(scenario)
    assert (c.energy_threshold, c.position_threshold, c.sigma_p_m, c.switch_rate_per_s) == (0.25, 0.5, 400.0, 0.1)
    assert (c.evaluation_period_s, c.switch_margin, c.min_tenure_s, c.comm_window_s, c.comm_recency_time_s,
            c.report_timeout_s) == (3600.0, 0.05, 3600.0, 3600.0, 600.0, 1800.0)


# ---------------------------------------------------------------- authority switch, Eq. 48


def test_authority_weights_are_powers_of_alpha():
    switch = AuthoritySwitch(from_leader=0, to_leader=2, start_step=100, alpha=LeaderConfig().alpha)
    # alpha^j, j = k - k0: 1, 0.22313, 0.049787, 0.011109, 0.0024788 (exp(-1.5 j)).
    expected = [1.0, 0.22313016, 0.04978707, 0.01110900, 0.00247875]
    for j, w in enumerate(expected):
        assert switch.outgoing_weight(100 + j) == pytest.approx(w, rel=1e-6)
        assert switch.incoming_weight(100 + j) == pytest.approx(1.0 - w, rel=1e-6)
    # Before the switch the outgoing leader has full authority.
    assert switch.outgoing_weight(99) == 1.0 and switch.outgoing_weight(0) == 1.0
    # The error contracts by alpha per step: after 10 steps (100 s) less than 3.1e-7 of the old command remains.
    assert switch.outgoing_weight(110) == pytest.approx(math.exp(-15.0), rel=1e-9)


def test_authority_blend():
    switch = AuthoritySwitch(from_leader=1, to_leader=3, start_step=10, alpha=0.5)
    u_current = np.array([0.2, 100.0])
    u_target = np.array([-0.2, 300.0])
    np.testing.assert_allclose(switch.blend(10, u_current, u_target), [0.2, 100.0])
    # j = 1: 0.5 * current + 0.5 * target = [0.0, 200.0]; j = 2: 0.25 / 0.75 -> [-0.1, 250.0].
    np.testing.assert_allclose(switch.blend(11, u_current, u_target), [0.0, 200.0])
    np.testing.assert_allclose(switch.blend(12, u_current, u_target), [-0.1, 250.0])
    with pytest.raises(ValueError):
        switch.blend(12, u_current, np.zeros(3))


@pytest.mark.parametrize("kwargs, field", [
    (dict(from_leader=1, to_leader=1, start_step=0, alpha=0.2), "to_leader"),
    (dict(from_leader=0, to_leader=1, start_step=-1, alpha=0.2), "start_step"),
    (dict(from_leader=0, to_leader=1, start_step=0, alpha=0.0), "alpha"),
    (dict(from_leader=0, to_leader=1, start_step=0, alpha=1.5), "alpha"),
])
def test_authority_switch_validation(kwargs, field):
    with pytest.raises(ValueError, match=f"AuthoritySwitch.{field}"):
        AuthoritySwitch(**kwargs)


# ---------------------------------------------------------------- messages


def test_trigger_numbers_match_leader_announcement():
    text = (MSG_DIR / "LeaderAnnouncement.msg").read_text()
    constants = {name: int(value) for name, value in re.findall(r"^uint8\s+TRIGGER_(\w+)=(\d+)", text, re.M)}
    assert constants == {t.name: int(t) for t in Trigger}


def test_candidate_score_maps_one_to_one_onto_the_message():
    fields = []
    for line in (MSG_DIR / "LeaderCandidateScore.msg").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            fields.append(line.split()[1])
    ours = list(CandidateScore.__dataclass_fields__)
    # The message counts gliders from 1 (glider_id = glider_index + 1); every other field has the same name.
    assert ours == ["glider_index" if f == "glider_id" else f for f in fields]
