"""Mode machine: dwell rule, blending continuity, fallback engagement, emergency reactivation."""

import math

import numpy as np
import pytest

from glider_dmpc.command import ActuatorCommand, CommandLimits
from glider_dmpc.modes import (Mode, ModeCandidates, ModeParameters, decide_mode, initial_mode_state,
                               requested_mode, step_modes)

DORMANT_CMD = ActuatorCommand(math.radians(3.0), 20.0, 0.0)
ACTIVE_CMD = ActuatorCommand(math.radians(20.0), 300.0, 1.0, 0.4)
FALLBACK_CMD = ActuatorCommand(math.radians(35.0), 20.0, -0.5)
ALL = ModeCandidates(dormant=DORMANT_CMD, active=ACTIVE_CMD, fallback=FALLBACK_CMD)


def _run(inputs, params=ModeParameters(), candidates=None, start=Mode.ACTIVE):
    state = initial_mode_state(start)
    outs = []
    for k, (t, zone, psi, reach) in enumerate(inputs):
        cands = ALL if candidates is None else candidates[k]
        out = step_modes(state, t, zone, psi, reach, cands, params)
        outs.append(out)
        state = out.state
    return outs


def _switch_times(outs, inputs):
    times = []
    for k in range(1, len(outs)):
        if outs[k].target_mode != outs[k - 1].target_mode:
            times.append(inputs[k][0])
    return times


@pytest.mark.parametrize("reading", ["silent_zone_suspension", "literal", "static_boundary"])
@pytest.mark.parametrize("dt", [10.0, 3.7])
def test_no_switch_within_dwell_random_sequences(reading, dt):
    rng = np.random.default_rng(7)
    params = ModeParameters(trigger_reading=reading)
    total = 0
    for trial in range(30):
        n = 400
        t = np.cumsum(rng.uniform(0.5, 2.0, n) * dt)
        zone = rng.random(n) < rng.uniform(0.2, 0.8)
        psi = np.clip(rng.normal(0.7, 0.2, n), 0, 1)
        reach = rng.random(n) < rng.uniform(0.5, 1.0)
        inputs = list(zip(t, zone, psi, reach))
        outs = _run(inputs, params)
        switches = _switch_times(outs, inputs)
        total += len(switches)
        assert np.all(np.diff(switches) >= params.dwell_s - 1e-6)
        # The dwell never holds a mode longer than needed: after the dwell has run out, the
        # mode in force is the one requested.
        last = -math.inf
        for out, (tt, z, p, r) in zip(outs, inputs):
            if out.decision.switched:
                last = tt
            wanted, _ = requested_mode(z, p, r, params)
            if tt - last >= params.dwell_s and not out.decision.switched:
                assert out.target_mode == wanted
    assert total > 100  # the property was exercised


def test_blended_commands_continuous():
    rng = np.random.default_rng(11)
    limits = CommandLimits()
    for dt in (10.0, 1.0):
        n = int(20000 / dt)
        t = np.arange(n) * dt
        # Candidates move slowly (at most 0.2 deg and 2 mL per s) but differ a lot between modes.
        def walk(lo, hi, step):
            x = np.cumsum(rng.uniform(-step, step, n) * dt) + rng.uniform(lo, hi)
            return np.clip(x, lo, hi)
        cands = []
        pa, ba, ha = walk(0, 0.6, 0.0035), walk(0, 400, 2.0), walk(-3, 3, 0.0035)
        pf, bf, hf = walk(0, 0.6, 0.0035), walk(0, 400, 2.0), walk(-3, 3, 0.0035)
        for k in range(n):
            cands.append(ModeCandidates(dormant=DORMANT_CMD,
                                        active=ActuatorCommand(pa[k], ba[k], ha[k]),
                                        fallback=ActuatorCommand(pf[k], bf[k], hf[k])))
        # Modes requested change often.
        zone = (t // 700) % 3 == 1
        psi = np.where((t // 1300) % 4 == 2, 0.9, 0.2)
        reach = (t // 900) % 3 != 0
        inputs = list(zip(t, zone, psi, reach))
        outs = _run(inputs, ModeParameters(), cands)
        modes = {o.mode for o in outs}
        assert Mode.TRANSITION in modes and Mode.FALLBACK in modes and Mode.DORMANT in modes
        pitch = np.array([o.command.pitch_cmd_rad for o in outs])
        buoy = np.array([o.command.buoyancy_cmd_ml for o in outs])
        head = np.array([o.command.heading_cmd_rad for o in outs])
        # Bound: |d sigma| <= 1.5 dt / T times the largest gap between candidates, plus the
        # candidates' own change per step.
        kmax = 1.5 * dt / 30.0
        assert np.max(np.abs(np.diff(pitch))) <= kmax * 0.6 + 0.0035 * dt + 1e-9
        assert np.max(np.abs(np.diff(buoy))) <= kmax * 400 + 2.0 * dt + 1e-9
        dh = np.abs((np.diff(head) + np.pi) % (2 * np.pi) - np.pi)
        assert np.max(dh) <= kmax * np.pi + 0.0035 * dt + 1e-9
        for o in outs:
            assert o.command.within(limits)
        # Without blending the same sequence jumps much more.
        raw = _run(inputs, ModeParameters(blending_enabled=False), cands)
        raw_b = np.array([o.command.buoyancy_cmd_ml for o in raw])
        assert np.max(np.abs(np.diff(raw_b))) > 1.5 * np.max(np.abs(np.diff(buoy)))


def test_transition_reports_and_fractions():
    inputs = [(10.0 * k, False, 0.2, k < 3) for k in range(10)]
    outs = _run(inputs)
    # Unreachable from k = 3: fallback is entered at once (no switch before), blended over 30 s.
    assert [o.mode for o in outs[:3]] == [Mode.ACTIVE] * 3
    assert outs[3].mode == Mode.TRANSITION and outs[3].transition_from_mode == Mode.ACTIVE
    assert outs[3].target_mode == Mode.FALLBACK
    assert outs[3].transition_fraction == 0.0
    assert outs[3].command == outs[2].command
    assert outs[4].transition_fraction == pytest.approx(3 * (1 / 3) ** 2 - 2 * (1 / 3) ** 3)
    assert outs[6].mode == Mode.FALLBACK and outs[6].transition_fraction == 1.0
    assert outs[6].transition_from_mode == Mode.FALLBACK
    assert outs[6].command == FALLBACK_CMD


def test_fallback_engages_exactly_when_unreachable_after_dwell():
    rng = np.random.default_rng(3)
    t = np.arange(2000) * 10.0
    reach = np.repeat(rng.random(200) < 0.5, 10)  # 100 s blocks
    inputs = [(tt, False, 0.1, bool(r)) for tt, r in zip(t, reach)]
    outs = _run(inputs)
    last_switch = -math.inf
    for out, (tt, _, _, r) in zip(outs, inputs):
        if out.decision.switched:
            last_switch = tt
        if tt - last_switch >= 30.0 and not out.decision.switched:
            assert (out.target_mode == Mode.FALLBACK) == (not r)
        # FALLBACK is only ever entered when the track is unreachable.
        if out.decision.switched and out.target_mode == Mode.FALLBACK:
            assert not r
    # Once the dwell allows it, the switch is immediate: within 30 s of the flag changing.
    changes = np.flatnonzero(np.diff(reach.astype(int))) + 1
    for c in changes:
        window = [o.target_mode for o in outs[c:c + 4]]
        assert (Mode.FALLBACK in window) == (not reach[c])


def test_emergency_reactivation_in_silent_zone():
    inputs = [(10.0 * k, k >= 2, 0.95 if k >= 10 else 0.3, True) for k in range(20)]
    outs = _run(inputs)
    assert outs[2].target_mode == Mode.DORMANT  # entered the zone: suspended
    assert outs[9].target_mode == Mode.DORMANT
    assert outs[10].target_mode == Mode.ACTIVE  # Psi >= Psi_th: reactivated inside the zone
    assert outs[10].mode == Mode.TRANSITION and outs[10].transition_from_mode == Mode.DORMANT
    assert outs[13].mode == Mode.ACTIVE
    # Exactly at the threshold counts as urgent.
    assert requested_mode(True, 0.7, True)[0] == Mode.ACTIVE
    assert requested_mode(True, np.nextafter(0.7, 0), True)[0] == Mode.DORMANT
    # Emergency with an unreachable track goes to fallback; suspension without emergency wins.
    assert requested_mode(True, 0.8, False)[0] == Mode.FALLBACK
    assert requested_mode(True, 0.2, False)[0] == Mode.DORMANT


def test_readings_differ():
    lit = ModeParameters(trigger_reading="literal")
    assert requested_mode(False, 0.2, True, lit)[0] == Mode.DORMANT
    assert requested_mode(False, 0.2, True)[0] == Mode.ACTIVE
    stat = ModeParameters(trigger_reading="static_boundary")
    assert requested_mode(True, 0.99, True, stat)[0] == Mode.DORMANT
    always = ModeParameters(trigger_reading="always_active")
    assert requested_mode(True, 0.0, True, always)[0] == Mode.ACTIVE
    nofb = ModeParameters(fallback_enabled=False)
    assert requested_mode(False, 0.2, False, nofb)[0] == Mode.ACTIVE
    with pytest.raises(ValueError):
        ModeParameters(trigger_reading="sometimes")


def test_fallback_to_active_blends_from_fallback_command():
    inputs = [(10.0 * k, False, 0.2, not (2 <= k < 8)) for k in range(16)]
    outs = _run(inputs)
    back = next(k for k in range(8, 16) if outs[k].decision.switched)
    assert outs[back].transition_from_mode == Mode.FALLBACK
    assert outs[back].command == outs[back - 1].command == FALLBACK_CMD
    mid = outs[back + 1]
    assert mid.mode == Mode.TRANSITION
    assert FALLBACK_CMD.buoyancy_cmd_ml < mid.command.buoyancy_cmd_ml < ACTIVE_CMD.buoyancy_cmd_ml


def test_eta_and_input_checks():
    out = _run([(0.0, False, 0.7, True)])[0]
    assert out.weight_scale_eta == pytest.approx(2.0)
    out = _run([(0.0, False, 0.7, True)], ModeParameters(adaptive_weight_enabled=False))[0]
    assert out.weight_scale_eta == 1.0
    state = _run([(100.0, False, 0.2, True)])[0].state
    with pytest.raises(ValueError):
        decide_mode(state, 50.0, False, 0.2, True)
    with pytest.raises(ValueError):
        decide_mode(state, 200.0, False, float("nan"), True)
    with pytest.raises(ValueError):
        # The mode in force needs its candidate.
        step_modes(state, 200.0, False, 0.2, True, ModeCandidates(dormant=DORMANT_CMD))
    # Out-of-limit candidates are clipped.
    wild = ModeCandidates(active=ActuatorCommand(2.0, 900.0, 0.0))
    out = step_modes(state, 200.0, False, 0.2, True, wild)
    assert out.command.within(CommandLimits())
