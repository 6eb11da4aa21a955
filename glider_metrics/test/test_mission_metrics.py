"""Table 4 indicators and mission statistics on synthetic series with hand-computed answers."""

import dataclasses
import json
import math

import numpy as np
import pytest

from glider_dmpc.modes import Mode
from glider_metrics.metrics import (COMMS_REASONS, PAPER_TABLE4, Indicators, LinkEvents, MissionSeries,
                                    average_energy_kj, default_tolerance_m, drops_per_link, energy_used_kj,
                                    formation_error_m, indicators, lateral_distance_m,
                                    lateral_distance_std_literal_m, lateral_distance_std_m,
                                    lateral_distance_std_per_glider_m, leader_switch_count,
                                    longitudinal_distance_m, max_relative_deflection_m, mode_switch_count,
                                    reconfiguration, reconfiguration_phase, reconfiguration_time_h,
                                    relative_deflection_peak, time_per_mode_s)

DT = 10.0
SPEED = 0.35
# The default scenario's V (FormationConfig.slot_offsets_m, 400 m spacing), [forward, left].
V_SLOTS = np.array([[0.0, 0.0], [-400.0, 400.0], [-400.0, -400.0], [-800.0, 800.0], [-800.0, -800.0]])
D, A, F, TR = int(Mode.DORMANT), int(Mode.ACTIVE), int(Mode.FALLBACK), int(Mode.TRANSITION)


def _rot(h):
    return np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])


def make_series(steps=100, slots=V_SLOTS, heading=0.0, deviation=None, leader=None, zone=None, energy=None,
                mode=None, origin=(-2500.0, 0.0), t0=0.0):
    """A formation moving along the track, glider i at leader + R (slot_i - slot_L) + R deviation_i.

    ``deviation`` (T, N, 2) is a track-frame error added to each glider (the leader's
    track position comes from glider 0's slot path: positions are rigid in the track frame).
    """
    n = slots.shape[0]
    t = t0 + DT * np.arange(steps)
    base = np.zeros((steps, n, 2))
    base[:, :, 0] = SPEED * (t - t0)[:, None]
    base += slots[None]
    if deviation is not None:
        base = base + deviation
    positions = np.asarray(origin) + base @ _rot(heading).T
    return MissionSeries(
        t_s=t,
        positions_m=positions,
        energy_j=np.zeros((steps, n)) if energy is None else energy,
        leader_index=np.zeros(steps, dtype=int) if leader is None else leader,
        mode=np.full((steps, n), A, dtype=np.int8) if mode is None else mode,
        in_silent_zone=np.zeros((steps, n), dtype=bool) if zone is None else zone,
        slot_offsets_m=slots,
        track_heading_rad=heading,
        dt_s=DT,
    )


def zone_steps(steps, n, spans):
    """in_silent_zone with glider i inside for steps spans[i] = (first, last) inclusive."""
    zone = np.zeros((steps, n), dtype=bool)
    for i, span in spans.items():
        zone[span[0]:span[1] + 1, i] = True
    return zone


# ------------------------------------------------------------------ geometry


def test_relative_distances_in_the_track_frame():
    dev = np.zeros((3, 5, 2))
    dev[:, 3] = [30.0, -70.0]
    s = make_series(steps=3, deviation=dev)
    lat, lon = lateral_distance_m(s), longitudinal_distance_m(s)
    np.testing.assert_allclose(lat[0], [0.0, 400.0, -400.0, 730.0, -800.0], atol=1e-9)
    np.testing.assert_allclose(lon[0], [0.0, -400.0, -400.0, -770.0, -800.0], atol=1e-9)
    np.testing.assert_allclose(formation_error_m(s)[0], [0.0, 0.0, 0.0, math.hypot(30.0, 70.0), 0.0], atol=1e-9)


def test_perfect_slots_give_zero_error_and_spread_and_reconfigure_at_phase_start():
    steps = 100
    zone = zone_steps(steps, 5, {i: (10, 19) for i in range(5)})
    s = make_series(steps=steps, zone=zone)
    np.testing.assert_allclose(formation_error_m(s), 0.0, atol=1e-9)
    phase = reconfiguration_phase(s)
    assert (phase.start_index, phase.stop_index, phase.zone_entered) == (20, 100, True)
    assert phase.start_time_h == pytest.approx(200.0 / 3600.0)
    assert lateral_distance_std_m(s) == pytest.approx(0.0, abs=1e-9)
    assert lateral_distance_std_literal_m(s) == pytest.approx(0.0, abs=1e-9)
    assert reconfiguration_time_h(s) == pytest.approx(200.0 / 3600.0)
    assert max_relative_deflection_m(s) == pytest.approx(0.0, abs=1e-9)


def test_phase_starts_after_the_last_glider_last_leaves():
    steps = 60
    # Glider 0 in 10..14, glider 3 in 12..25, glider 1 flickers 5..6 and again 27..29; 2 and 4 never.
    zone = zone_steps(steps, 5, {0: (10, 14), 3: (12, 25), 1: (5, 6)})
    zone[27:30, 1] = True
    phase = reconfiguration_phase(make_series(steps=steps, zone=zone))
    assert phase.start_index == 30
    assert phase.as_slice() == slice(30, 60)


def test_no_zone_means_phase_from_step_zero_and_zone_until_end_means_empty():
    s = make_series(steps=20)
    phase = reconfiguration_phase(s)
    assert (phase.start_index, phase.zone_entered, phase.start_time_h) == (0, False, 0.0)
    stuck = make_series(steps=20, zone=zone_steps(20, 5, {2: (5, 19)}))
    phase = reconfiguration_phase(stuck)
    assert phase.empty and phase.start_time_h is None
    assert reconfiguration_time_h(stuck) is None
    assert lateral_distance_std_m(stuck) is None
    out = indicators(stuck).to_json_dict()
    assert out["reconfiguration_time_h"] is None and out["lateral_distance_std_m"] is None


# ------------------------------------------------------------------ lateral spread


def test_sinusoidal_lateral_offset_has_std_amplitude_over_root_two():
    steps, amp = 4020, 100.0
    zone = zone_steps(steps, 5, {i: (0, 19) for i in range(5)})
    dev = np.zeros((steps, 5, 2))
    k = np.arange(steps)
    dev[:, 1, 1] = amp * np.sin(2.0 * math.pi * k / 37.3)  # not a whole number of steps per period
    s = make_series(steps=steps, zone=zone, deviation=dev)
    per = lateral_distance_std_per_glider_m(s)
    assert math.isnan(per[0])  # the leader is never a follower
    assert per[1] == pytest.approx(70.71068, rel=1e-3)  # A / sqrt(2)
    np.testing.assert_allclose(per[2:], 0.0, atol=1e-9)
    # Mean over the four followers: A / (4 sqrt(2)).
    assert lateral_distance_std_m(s) == pytest.approx(17.67767, rel=1e-3)
    # Leader unchanged: the literal reading is the same number.
    assert lateral_distance_std_literal_m(s) == pytest.approx(lateral_distance_std_m(s), abs=1e-9)


def test_sinusoid_over_whole_periods_is_exact_and_only_the_phase_counts():
    steps = 220
    zone = zone_steps(steps, 5, {0: (0, 19)})
    dev = np.zeros((steps, 5, 2))
    dev[20:, 4, 1] = 50.0 * np.sin(2.0 * math.pi * np.arange(200) / 20.0)
    dev[:20, 4, 1] = 5000.0  # before the phase: ignored by the spread
    s = make_series(steps=steps, zone=zone, deviation=dev)
    assert lateral_distance_std_per_glider_m(s)[4] == pytest.approx(50.0 / math.sqrt(2.0), rel=1e-12)
    # Longitudinal error does not enter the lateral spread.
    dev2 = dev.copy()
    dev2[20:, 4, 0] = 300.0 * np.cos(np.arange(200))
    s2 = make_series(steps=steps, zone=zone, deviation=dev2)
    assert lateral_distance_std_m(s2) == pytest.approx(lateral_distance_std_m(s), rel=1e-12)


def test_leader_switch_mid_phase_literal_and_chosen_readings_differ():
    # Three gliders in slots (0,0), (-400,400), (-400,-400), a rigid formation; leader 0
    # for steps 0..49, leader 1 for 50..99; no zone, so the phase is the whole mission.
    slots = V_SLOTS[:3]
    leader = np.array([0] * 50 + [1] * 50)
    s = make_series(steps=100, slots=slots, leader=leader)
    # By hand: glider 0 follows over 50..99 at lateral -400 (std 0); glider 1 over 0..49
    # at +400 (std 0); glider 2 over all 100 steps at -400 then -800: std 200.
    # Literal, weighted by follower samples: (0*50 + 0*50 + 200*100) / 200 = 100.
    # Chosen (deviation from the desired lateral distance for the current leader): 0.
    np.testing.assert_allclose(lateral_distance_std_per_glider_m(s, literal=True), [0.0, 0.0, 200.0], atol=1e-9)
    assert lateral_distance_std_literal_m(s) == pytest.approx(100.0)
    assert lateral_distance_std_m(s) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(formation_error_m(s), 0.0, atol=1e-9)
    assert reconfiguration_time_h(s) == pytest.approx(0.0)
    assert leader_switch_count(s) == 1


# ------------------------------------------------------------------ reconfiguration time


def _decaying(steps=3000, start=20, tau_s=3600.0, e0=1000.0):
    zone = zone_steps(steps, 5, {i: (0, start - 1) for i in range(5)})
    t = DT * np.arange(steps)
    dev = np.zeros((steps, 5, 2))
    dev[:, 2, 1] = e0 * np.exp(-np.maximum(t - DT * start, 0.0) / tau_s)
    return zone, dev


def test_step_error_decaying_below_tolerance_at_a_known_time():
    zone, dev = _decaying()
    s = make_series(steps=3000, zone=zone, deviation=dev)
    # 1000 exp(-(t - 200 s) / 3600 s) <= 100 once t - 200 >= 3600 ln 10 = 8289.3 s: the first
    # 10 s step is t = 200 + 8290 = 8490 s = 2.358333 h (at 8480 s the error is 100.26 m).
    rec = reconfiguration(s, tolerance_m=100.0)
    assert rec.reached and rec.index == 849
    assert rec.time_h == pytest.approx(8490.0 / 3600.0)
    assert reconfiguration_time_h(s, tolerance_m=100.0) == pytest.approx(2.358333, abs=1e-6)
    # A later excursion beyond the tolerance postpones it past the excursion.
    dev[1500, 3] = [0.0, 150.0]
    s2 = make_series(steps=3000, zone=zone, deviation=dev)
    assert reconfiguration_time_h(s2, tolerance_m=100.0) == pytest.approx(15010.0 / 3600.0)


def test_reconfiguration_counts_only_from_the_phase_start():
    zone = zone_steps(50, 5, {1: (0, 29)})
    s = make_series(steps=50, zone=zone)  # in formation all along
    assert reconfiguration(s, tolerance_m=1.0).index == 30
    assert reconfiguration_time_h(s, tolerance_m=1.0) == pytest.approx(300.0 / 3600.0)
    s_late = make_series(steps=50, zone=zone, t0=1800.0)  # mission time counts from t_s[0]
    assert reconfiguration_time_h(s_late, tolerance_m=1.0) == pytest.approx(300.0 / 3600.0)


def test_never_reconfigured_gives_none_and_a_flag():
    zone, dev = _decaying(steps=200)
    s = make_series(steps=200, zone=zone, deviation=dev)
    rec = reconfiguration(s, tolerance_m=100.0)
    assert rec.time_h is None and rec.index is None and not rec.reached
    ind = indicators(s, tolerance_m=100.0)
    assert ind.reconfiguration_time_h is None and not ind.reconfigured
    text = json.dumps(ind.to_json_dict(), allow_nan=False)
    assert '"reconfiguration_time_h": null' in text


def test_default_tolerance_is_half_the_closest_slot_distance():
    s = make_series(steps=2)
    # Closest V slots: (0,0)-(-400,400) and (-400,400)-(-800,800), 400 sqrt(2) apart.
    assert default_tolerance_m(s) == pytest.approx(282.842712, abs=1e-6)
    assert reconfiguration(s).tolerance_m == pytest.approx(282.842712, abs=1e-6)
    column = make_series(steps=2, slots=np.array([[0.0, 0.0], [-400.0, 0.0], [-800.0, 0.0]]))
    assert default_tolerance_m(column) == pytest.approx(200.0)
    with pytest.raises(ValueError, match="tolerance_m"):
        reconfiguration(s, tolerance_m=0.0)


# ------------------------------------------------------------------ deflection, energy


def test_max_deflection_of_a_known_spike():
    dev = np.zeros((100, 5, 2))
    dev[50, 3] = [300.0, -400.0]
    dev[70, 1] = [0.0, 450.0]
    s = make_series(steps=100, deviation=dev)
    peak = relative_deflection_peak(s)
    assert (peak.value_m, peak.step_index, peak.glider_index) == (pytest.approx(500.0), 50, 3)
    assert peak.time_h == pytest.approx(500.0 / 3600.0)
    assert max_relative_deflection_m(s) == pytest.approx(500.0)
    lat = relative_deflection_peak(s, "lateral")
    assert (lat.value_m, lat.step_index, lat.glider_index) == (pytest.approx(450.0), 70, 1)
    ind = indicators(s, deflection_reading="lateral")
    assert ind.max_relative_deflection_m == pytest.approx(450.0)
    assert ind.max_relative_deflection_norm_m == pytest.approx(500.0)
    assert ind.max_longitudinal_deviation_m == pytest.approx(300.0)


def test_leader_displacement_shows_in_every_follower():
    # The leader 600 m to the left of its track position: every follower is 600 m off its slot.
    dev = np.zeros((10, 5, 2))
    dev[4, 0] = [0.0, 600.0]
    s = make_series(steps=10, deviation=dev)
    np.testing.assert_allclose(formation_error_m(s)[4], [0.0, 600.0, 600.0, 600.0, 600.0], atol=1e-9)


def test_energy_of_linear_ramps():
    steps = 9001  # 0 .. 90000 s = 25 h
    t = DT * np.arange(steps)
    power_w = np.array([1.2, 1.3, 1.4, 1.5, 1.6])
    energy = 500.0 + t[:, None] * power_w[None, :]  # an initial offset does not count
    s = make_series(steps=steps, energy=energy)
    np.testing.assert_allclose(energy_used_kj(s), [108.0, 117.0, 126.0, 135.0, 144.0])
    assert average_energy_kj(s) == pytest.approx(126.0)
    assert indicators(s).mission_duration_h == pytest.approx(25.0)


# ------------------------------------------------------------------ switches, modes, comms


def test_mode_switch_counts_and_time_per_mode():
    mode = np.array([
        [D, D, TR, TR, A, A, A, TR, F, F],   # D -> A -> F: 2 switches
        [A] * 10,                            # none
        [D, A, D, A, A, A, A, A, A, TR],     # D->A, A->D, D->A, and a blend still running: 4
    ], dtype=np.int8).T
    s = make_series(steps=10, slots=V_SLOTS[:3], mode=mode)
    np.testing.assert_array_equal(mode_switch_count(s), [2, 0, 4])
    tpm = time_per_mode_s(s)
    np.testing.assert_allclose(tpm.dormant_s, [20.0, 0.0, 20.0])
    np.testing.assert_allclose(tpm.active_s, [30.0, 100.0, 70.0])
    np.testing.assert_allclose(tpm.fallback_s, [20.0, 0.0, 0.0])
    np.testing.assert_allclose(tpm.transition_s, [30.0, 0.0, 10.0])
    np.testing.assert_allclose(tpm.for_mode(Mode.ACTIVE), tpm.active_s)
    assert indicators(s).to_json_dict()["time_per_mode"]["fallback_s"] == [20.0, 0.0, 0.0]


def test_leader_switch_count():
    leader = np.array([0, 0, 2, 2, 2, 0, 0, 1, 1, 1])
    assert leader_switch_count(make_series(steps=10, leader=leader)) == 3


def test_drops_per_link():
    events = LinkEvents(source_index=np.array([0, 0, 0, 1, 1, 2, 0]),
                        destination_index=np.array([1, 1, 2, 0, 0, 0, 1]),
                        reason=np.array([0, 1, 2, 1, 1, 3, 4]),
                        delivered=np.array([True, False, False, False, False, False, False]))
    counts = drops_per_link(events, 3)
    assert counts.shape == (3, 3, len(COMMS_REASONS))
    expected = np.zeros((3, 3, 5), dtype=int)
    expected[0, 1, 0] = 1
    expected[0, 1, 1] = 1
    expected[0, 2, 2] = 1
    expected[1, 0, 1] = 2
    expected[2, 0, 3] = 1
    expected[0, 1, 4] = 1
    np.testing.assert_array_equal(counts, expected)
    assert counts[0, 1, 1:].sum() == 2  # drops on link 0 -> 1
    empty = LinkEvents(np.array([], dtype=int), np.array([], dtype=int), np.array([], dtype=int),
                       np.array([], dtype=bool))
    assert drops_per_link(empty, 2).sum() == 0
    with pytest.raises(ValueError, match="delivered"):
        LinkEvents(np.array([0]), np.array([1]), np.array([1]), np.array([True]))
    with pytest.raises(ValueError, match="destination_index"):
        drops_per_link(LinkEvents(np.array([0]), np.array([3]), np.array([0]), np.array([True])), 3)
    with pytest.raises(ValueError, match="reason"):
        LinkEvents(np.array([0]), np.array([1]), np.array([9]), np.array([False]))


def test_comms_reason_codes_match_the_message():
    msg = pytest.importorskip("glider_msgs.msg")
    ev = msg.CommsEvent
    assert [ev.REASON_DELIVERED, ev.REASON_SILENT_ZONE, ev.REASON_RANGE, ev.REASON_RANDOM_LOSS,
            ev.REASON_NODE_DOWN] == [COMMS_REASONS.index(r) for r in COMMS_REASONS]


# ------------------------------------------------------------------ invariance, output


def _rich_series(heading):
    steps = 400
    zone = zone_steps(steps, 5, {i: (30 + i, 60 + 2 * i) for i in range(5)})
    dev = np.zeros((steps, 5, 2))
    k = np.arange(steps)
    dev[:, 1, 1] = 120.0 * np.sin(k / 7.0)
    dev[:, 3, 0] = 900.0 * np.exp(-k / 90.0)
    dev[:, 4] = np.stack([40.0 * np.cos(k / 5.0), -250.0 * np.exp(-k / 60.0)], axis=1)
    leader = np.where(k < 200, 0, 2)
    energy = np.cumsum(np.full((steps, 5), 45.0) + np.arange(5), axis=0)
    mode = np.where(zone, D, A).astype(np.int8)
    return make_series(steps=steps, heading=heading, deviation=dev, leader=leader, zone=zone, energy=energy,
                       mode=mode, origin=(1234.0, -567.0))


def test_rotated_track_gives_the_same_numbers():
    east = indicators(_rich_series(0.0), tolerance_m=150.0).to_json_dict()
    rotated = indicators(_rich_series(math.radians(30.0)), tolerance_m=150.0).to_json_dict()
    assert east["leader_switch_count"] == 1 and east["reconfigured"]
    assert east["lateral_distance_std_m"] != pytest.approx(east["lateral_distance_std_literal_m"])
    assert east.keys() == rotated.keys()
    for key, value in east.items():
        if isinstance(value, float):
            assert rotated[key] == pytest.approx(value, rel=1e-9, abs=1e-6), key
        elif isinstance(value, list) and value and isinstance(value[0], float):
            assert rotated[key] == pytest.approx(value, rel=1e-9, abs=1e-6), key
        else:
            assert rotated[key] == value, key


def test_json_dict_keys_and_no_nan():
    s = make_series(steps=50, zone=zone_steps(50, 5, {0: (0, 9)}))
    ind = indicators(s)
    assert isinstance(ind, Indicators)
    out = ind.to_json_dict()
    assert list(out)[:4] == ["reconfiguration_time_h", "max_relative_deflection_m", "lateral_distance_std_m",
                             "average_energy_kj"]
    # Glider 0 leads throughout: its per-glider spread is undefined -> null, not NaN.
    assert out["lateral_distance_std_per_glider_m"][0] is None
    json.dumps(out, allow_nan=False)
    single = make_series(steps=5, slots=V_SLOTS[:1])
    out1 = indicators(single).to_json_dict()
    assert out1["lateral_distance_std_m"] is None and out1["max_relative_deflection_m"] == 0.0
    json.dumps(out1, allow_nan=False)


def test_paper_table4():
    assert set(PAPER_TABLE4) == {"enhanced_dmpc", "conventional_mpc", "adrc"}
    d, m, a = PAPER_TABLE4["enhanced_dmpc"], PAPER_TABLE4["conventional_mpc"], PAPER_TABLE4["adrc"]
    assert (d.reconfiguration_time_h, m.reconfiguration_time_h, a.reconfiguration_time_h) == (13.3, 14.8, 15.4)
    assert (d.max_relative_deflection_m, m.max_relative_deflection_m, a.max_relative_deflection_m) == (
        1934.0, 2230.0, 2754.0)
    assert (d.lateral_distance_std_m, m.lateral_distance_std_m, a.lateral_distance_std_m) == (291.0, 352.0, 502.0)
    assert (d.average_energy_kj, m.average_energy_kj, a.average_energy_kj) == (121.8, 122.9, 122.4)
    # The paper's "42% and 17% lower than ADRC and conventional MPC".
    assert round(100 * (1 - d.lateral_distance_std_m / a.lateral_distance_std_m)) == 42
    assert round(100 * (1 - d.lateral_distance_std_m / m.lateral_distance_std_m)) == 17
    assert list(d.to_json_dict()) == list(Indicators.TABLE4_KEYS)
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.average_energy_kj = 0.0
    with pytest.raises(TypeError):
        PAPER_TABLE4["pid"] = d


# ------------------------------------------------------------------ validation


def _fields(**override):
    s = make_series(steps=5)
    values = {f.name: getattr(s, f.name) for f in dataclasses.fields(MissionSeries)}
    values.update(override)
    return values


@pytest.mark.parametrize("override, field_name, expected", [
    ({"positions_m": np.zeros((5, 5))}, "positions_m", r"\(T, N, 2\)"),
    ({"positions_m": np.zeros((4, 5, 2))}, "positions_m", r"\(T, N, 2\)"),
    ({"energy_j": np.zeros((5, 4))}, "energy_j", r"\(T, N\) = \(5, 5\)"),
    ({"leader_index": np.zeros(4, dtype=int)}, "leader_index", r"\(T,\) = \(5,\)"),
    ({"mode": np.zeros((5, 5, 1), dtype=int)}, "mode", r"\(T, N\) = \(5, 5\)"),
    ({"in_silent_zone": np.zeros(5, dtype=bool)}, "in_silent_zone", r"\(T, N\) = \(5, 5\)"),
    ({"slot_offsets_m": np.zeros((5, 3))}, "slot_offsets_m", r"\(N, 2\) = \(5, 2\)"),
    ({"t_s": np.zeros((5, 1))}, "t_s", r"\(T,\)"),
])
def test_validation_names_the_field_and_shape(override, field_name, expected):
    with pytest.raises(ValueError, match=rf"MissionSeries\.{field_name}: expected shape {expected}"):
        MissionSeries(**_fields(**override))


def test_validation_of_values():
    pos = make_series(steps=5).positions_m.copy()
    pos[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match=r"positions_m: non-finite value at index \(2, 1, 0\)"):
        MissionSeries(**_fields(positions_m=pos))
    with pytest.raises(ValueError, match="t_s: must be strictly increasing"):
        MissionSeries(**_fields(t_s=np.array([0.0, 10.0, 10.0, 20.0, 30.0])))
    with pytest.raises(ValueError, match="t_s: steps must be uniform"):
        MissionSeries(**_fields(t_s=np.array([0.0, 10.0, 20.0, 35.0, 45.0])))
    energy = np.zeros((5, 5))
    energy[3, 2] = 5.0
    with pytest.raises(ValueError, match=r"energy_j: must be non-decreasing .*glider 2 decreases at step 4"):
        MissionSeries(**_fields(energy_j=energy))
    with pytest.raises(ValueError, match=r"leader_index: values must lie in \[0, N - 1 = 4\]"):
        MissionSeries(**_fields(leader_index=np.array([0, 0, 5, 0, 0])))
    mode = np.ones((5, 5), dtype=np.int8)
    mode[1, 1] = 7
    with pytest.raises(ValueError, match="mode: values must be Mode codes"):
        MissionSeries(**_fields(mode=mode))
    with pytest.raises(ValueError, match="leader_index: expected integers"):
        MissionSeries(**_fields(leader_index=np.full(5, 0.5)))
    with pytest.raises(ValueError, match="dt_s: must be > 0"):
        MissionSeries(**_fields(dt_s=0.0))
    with pytest.raises(ValueError, match="track_heading_rad: must be finite"):
        MissionSeries(**_fields(track_heading_rad=math.inf))
    with pytest.raises(ValueError, match="deflection_reading"):
        indicators(make_series(steps=5), deflection_reading="longitudinal")


def test_series_is_immutable_and_copies_its_inputs():
    pos = make_series(steps=5).positions_m.copy()
    s = MissionSeries(**_fields(positions_m=pos))
    pos[0, 0, 0] = 1e9
    assert s.positions_m[0, 0, 0] != 1e9
    with pytest.raises(ValueError):
        s.positions_m[0, 0, 0] = 1.0
    assert s.step_count == 5 and s.glider_count == 5
