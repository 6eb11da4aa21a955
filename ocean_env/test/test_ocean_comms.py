"""The comms channel: silent zones, range, node down, priority, random loss, determinism, scenario fields."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from ocean_env.comms import (NOT_ATTEMPTED, CommsEventRecord, CommsModel, CommsParameters, DropReason, MessageKind,
                             derive_comms_seed, pair_word_index)
from ocean_env.scenario import CommsConfig, LeaderParams, ScenarioError, default_scenario_path, load_scenario
from ocean_env.scenario import scenario_from_mapping, scenario_names
from ocean_env.schema import FieldError
from ocean_env.silent_zones import SilentZone, in_any_zone

MINIMAL = {'name': 'comms', 'seed': 7}
ZONE = SilentZone(name='z', x_min_m=-500.0, x_max_m=500.0)
ALL_UP = np.ones(5, dtype=bool)


def model(n=5, *, loss=0.0, zones=(ZONE,), blocks=True, seed=11, range_m=8000.0):
    params = CommsParameters(range_limit_m=range_m, loss_probability=loss, silent_zone_blocks=blocks, seed=seed,
                             silent_zones=zones)
    return CommsModel(params, n)


def line_positions(xs):
    return np.array([[x, 100.0 * k] for k, x in enumerate(xs)], dtype=float)


def hand_draws(seed, step, kind, n):
    """The documented draws, written out independently: Philox key from SeedSequence(seed), counter
    [0, 0, kind, step], raw words taken shell by shell (row m up to the diagonal, then column m above it)."""
    key = np.random.SeedSequence(seed).generate_state(2, np.uint64)
    words = np.random.Philox(key=key, counter=np.array([0, 0, kind, step], dtype=np.uint64)).random_raw(n * n)
    u = np.empty((n, n))
    w = 0
    for m in range(n):
        for j in range(m + 1):
            u[m, j] = (int(words[w]) >> 11) * 2.0**-53
            w += 1
        for i in range(m):
            u[i, m] = (int(words[w]) >> 11) * 2.0**-53
            w += 1
    return u


def expected_reasons(positions, alive, u, p, zones, blocks, range_m):
    """Pair by pair, the documented priority (node down, silent zone, range, random loss)."""
    n = len(positions)
    out = np.full((n, n), NOT_ATTEMPTED, dtype=int)
    for s in range(n):
        for r in range(n):
            if s == r:
                continue
            silent = [blocks and any(z.x_min_m <= x <= z.x_max_m and z.y_min_m <= y <= z.y_max_m for z in zones)
                      for x, y in (positions[s], positions[r])]
            distance = math.dist(positions[s], positions[r])
            if not (alive[s] and alive[r]):
                out[s, r] = 4
            elif any(silent):
                out[s, r] = 1
            elif distance > range_m:
                out[s, r] = 2
            elif u[s, r] < p:
                out[s, r] = 3
            else:
                out[s, r] = 0
    return out


def test_reason_numbers_match_the_message_definition():
    assert [(r.name, int(r)) for r in DropReason] == [('DELIVERED', 0), ('SILENT_ZONE', 1), ('RANGE', 2),
                                                      ('RANDOM_LOSS', 3), ('NODE_DOWN', 4)]
    try:
        from glider_msgs.msg import CommsEvent
    except ImportError:
        pytest.skip('glider_msgs not built')
    for reason in DropReason:
        assert getattr(CommsEvent, f'REASON_{reason.name}') == reason
    assert [(k.name, int(k)) for k in MessageKind] == [('TRAJECTORY', 0), ('LEADER_ANNOUNCEMENT', 1), ('REPORT', 2)]


def test_a_glider_in_a_silent_zone_neither_sends_nor_receives():
    positions = line_positions([-2000.0, -1000.0, 0.0, 1000.0, 2000.0])  # glider 2 in the zone
    d = model().deliver(5, MessageKind.TRAJECTORY, positions, ALL_UP)
    for s in range(5):
        for r in range(5):
            if s == r:
                assert d.reason[s, r] == NOT_ATTEMPTED and not d.attempted[s, r] and not d.delivered[s, r]
            elif 2 in (s, r):
                assert d.reason[s, r] == DropReason.SILENT_ZONE and not d.delivered[s, r]
            else:
                assert d.reason[s, r] == DropReason.DELIVERED and d.delivered[s, r]
    # Not blocking: everything in range gets through; no zones at all: the same.
    for m in (model(blocks=False), model(zones=())):
        d = m.deliver(5, MessageKind.TRAJECTORY, positions, ALL_UP)
        assert d.delivered.sum() == 20 and np.array_equal(d.delivered, ~np.eye(5, dtype=bool))


def test_zone_boundary_is_closed_and_matches_silent_zone_membership():
    positions = line_positions([500.0, -500.0, 500.0001, -3000.0, 3000.0])
    d = model().deliver(0, MessageKind.REPORT, positions, ALL_UP)
    assert (d.reason[0, 3], d.reason[1, 3], d.reason[2, 3]) == (1, 1, 0)
    rng = np.random.default_rng(3)
    zones = (ZONE, SilentZone(name='box', x_min_m=1000.0, x_max_m=2000.0, y_min_m=-300.0, y_max_m=300.0))
    m = model(8, zones=zones, range_m=math.inf)
    for step in range(50):
        positions = np.column_stack([rng.choice([-500.0, 500.0, 1000.0, 2000.0, 0.0, 1500.0, -600.0, 2500.0], 8),
                                     rng.choice([-300.0, 300.0, 0.0, 301.0, -1e4], 8)])
        inside = in_any_zone(zones, positions[:, 0], positions[:, 1])
        d = m.deliver(step, MessageKind.TRAJECTORY, positions, np.ones(8, dtype=bool))
        blocked = (inside[:, None] | inside[None, :]) & ~np.eye(8, dtype=bool)
        assert np.array_equal(d.reason == DropReason.SILENT_ZONE, blocked)


def test_range_limit_with_hand_placed_gliders():
    positions = np.array([[0.0, 0.0], [7999.0, 0.0], [0.0, 8001.0], [-8000.0, 0.0]])
    m = model(4, zones=())
    d = m.deliver(3, MessageKind.LEADER_ANNOUNCEMENT, positions, np.ones(4, dtype=bool))
    assert d.distance_m[0, 1] == 7999.0 and d.distance_m[0, 2] == 8001.0 and d.distance_m[0, 3] == 8000.0
    assert d.distance_m[1, 2] == pytest.approx(math.hypot(7999.0, 8001.0), rel=1e-15)
    assert np.array_equal(d.distance_m, d.distance_m.T) and np.all(np.diagonal(d.distance_m) == 0.0)
    expected = np.array([[255, 0, 2, 0],   # 7999 m in range, 8001 m not, exactly 8000 m in range
                         [0, 255, 2, 2],
                         [2, 2, 255, 2],
                         [0, 2, 2, 255]])
    assert np.array_equal(d.reason, expected)
    assert np.array_equal(d.delivered, expected == 0)
    unlimited = model(4, zones=(), range_m=math.inf).deliver(3, MessageKind.REPORT, positions * 1e3,
                                                             np.ones(4, dtype=bool))
    assert unlimited.delivered.sum() == 12


def test_node_down_drops_both_directions():
    alive = np.array([True, False, True, True, True])
    positions = line_positions([-3000.0, -2000.0, 1000.0, 2000.0, 3000.0])
    d = model().deliver(9, MessageKind.REPORT, positions, alive)
    for s in range(5):
        for r in range(5):
            if s != r:
                assert d.reason[s, r] == (DropReason.NODE_DOWN if 1 in (s, r) else DropReason.DELIVERED)


def test_priority_node_down_then_silent_zone_then_range_then_random_loss():
    # g0 dead, in the zone, 9 km from g3; g1 in the zone, 8.9 km from g3; g2, g3, g4 outside;
    # g2-g3 11 km apart; g2-g4 1 km apart. Loss 0.999: almost every draw is a loss.
    positions = np.array([[0.0, 0.0], [100.0, 0.0], [-2000.0, 0.0], [9000.0, 0.0], [-3000.0, 0.0]])
    alive = np.array([False, True, True, True, True])
    m = model(loss=0.999, seed=5)
    step = next(k for k in range(100) if np.all(hand_draws(5, k, 0, 5)[~np.eye(5, dtype=bool)] < 0.999))
    d = m.deliver(step, MessageKind.TRAJECTORY, positions, alive)
    assert d.reason[0, 3] == d.reason[3, 0] == DropReason.NODE_DOWN      # down + silent + range + loss
    assert d.reason[0, 1] == DropReason.NODE_DOWN                         # down + silent (both) + loss
    assert d.reason[1, 3] == d.reason[3, 1] == DropReason.SILENT_ZONE    # silent + range + loss
    assert d.reason[1, 2] == DropReason.SILENT_ZONE                       # silent + loss
    assert d.reason[2, 3] == d.reason[3, 2] == DropReason.RANGE          # range + loss
    assert d.reason[2, 4] == d.reason[4, 2] == DropReason.RANDOM_LOSS    # loss only
    assert not d.delivered.any()


def test_every_pair_follows_the_documented_rule_on_random_configurations():
    rng = np.random.default_rng(21)
    zones = (ZONE, SilentZone(name='box', x_min_m=3000.0, x_max_m=4000.0, y_min_m=0.0, y_max_m=1000.0))
    for n in (1, 2, 5, 7):
        for blocks in (True, False):
            m = model(n, loss=0.4, zones=zones, blocks=blocks, seed=99, range_m=5000.0)
            for step in rng.integers(0, 2**40, size=15).tolist():
                kind = MessageKind(int(rng.integers(3)))
                positions = rng.uniform([-4000.0, -1500.0], [6000.0, 1500.0], size=(n, 2))
                alive = rng.random(n) < 0.8
                d = m.deliver(step, kind, positions, alive)
                u = hand_draws(99, step, int(kind), n)
                assert np.array_equal(d.reason, expected_reasons(positions, alive, u, 0.4, zones, blocks, 5000.0))
                assert np.array_equal(m.loss_draws(step, kind), u)


def test_random_loss_rate_is_within_a_binomial_band():
    p, steps, n = 0.3, 2000, 5
    m = model(n, loss=p, zones=(), seed=2024)
    positions = line_positions([0.0, 300.0, 600.0, 900.0, 1200.0])
    lost = {kind: np.zeros((steps, n, n), dtype=bool) for kind in MessageKind}
    for step in range(steps):
        for kind in MessageKind:
            d = m.deliver(step, kind, positions, ALL_UP)
            assert set(np.unique(d.reason[d.attempted])) <= {0, 3}
            lost[kind][step] = d.reason == DropReason.RANDOM_LOSS
    off = ~np.eye(n, dtype=bool)
    trials = steps * off.sum()
    band = 4.0 * math.sqrt(trials * p * (1 - p))
    for kind in MessageKind:
        count = lost[kind][:, off].sum()
        assert abs(count - trials * p) <= band, (kind, count, trials * p, band)
    # Kinds draw independently: both lost with probability p^2.
    both = (lost[MessageKind.TRAJECTORY] & lost[MessageKind.REPORT])[:, off].sum()
    assert abs(both - trials * p * p) <= 4.0 * math.sqrt(trials * p * p * (1 - p * p))
    # And a pair's two directions are distinct draws.
    forward, backward = lost[MessageKind.TRAJECTORY][:, 0, 1], lost[MessageKind.TRAJECTORY][:, 1, 0]
    assert abs((forward & backward).sum() - steps * p * p) <= 4.0 * math.sqrt(steps * p * p * (1 - p * p))


def test_outcome_independent_of_call_order_and_of_the_other_pairs():
    positions = line_positions([-3000.0, -1000.0, 0.0, 2500.0, 6000.0])
    alive = np.array([True, True, True, False, True])
    calls = [(step, kind) for step in range(60) for kind in MessageKind]
    a = model(loss=0.5)
    forward = {c: a.deliver(c[0], c[1], positions, alive).reason for c in calls}
    b = model(loss=0.5)
    rng = np.random.default_rng(8)
    for index in rng.permutation(len(calls)):
        step, kind = calls[index]
        b.loss_draws(int(rng.integers(1000)), MessageKind.REPORT)  # unrelated draws in between
        attempted = rng.random((5, 5)) < 0.5
        np.fill_diagonal(attempted, False)
        d = b.deliver(step, kind, positions, alive, attempted)
        assert np.array_equal(d.reason[attempted], forward[step, kind][attempted])
        assert np.all(d.reason[~attempted] == NOT_ATTEMPTED) and not d.delivered[~attempted].any()
        single = np.zeros((5, 5), dtype=bool)
        single[4, 0] = True
        assert b.deliver(step, kind, positions, alive, single).reason[4, 0] == forward[step, kind][4, 0]
    # A pair's draw does not depend on the formation size either.
    small, large = model(3, loss=0.5), model(6, loss=0.5)
    for step in range(20):
        assert np.array_equal(small.loss_draws(step, 1), large.loss_draws(step, 1)[:3, :3])


def test_pair_word_index_enumerates_each_word_once():
    for n in (1, 2, 5, 20):
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing='ij')
        assert sorted(pair_word_index(i, j).ravel().tolist()) == list(range(n * n))


def test_same_seed_same_outcome_different_seed_different():
    positions = line_positions([-3000.0, -2000.0, 1000.0, 2000.0, 3000.0])

    def run(seed):
        m = model(loss=0.3, seed=seed)
        return np.stack([m.deliver(k, kind, positions, ALL_UP).reason for k in range(40) for kind in MessageKind])

    assert np.array_equal(run(1), run(1))
    assert not np.array_equal(run(1), run(2))
    s1 = scenario_from_mapping({**MINIMAL, 'comms': {'loss_probability': 0.3}})
    s2 = scenario_from_mapping({**MINIMAL, 'comms': {'loss_probability': 0.3, 'seed_offset': 2}})
    s3 = scenario_from_mapping({**MINIMAL, 'seed': 8, 'comms': {'loss_probability': 0.3}})
    seeds = [CommsParameters.from_scenario(s).seed for s in (s1, s2, s3)]
    assert len(set(seeds)) == 3
    assert seeds[0] == int(np.random.SeedSequence([7, 1]).generate_state(1, np.uint64)[0]) == derive_comms_seed(7, 1)
    draws = [CommsModel.from_scenario(s).loss_draws(0, MessageKind.TRAJECTORY) for s in (s1, s2, s3)]
    assert not np.array_equal(draws[0], draws[1]) and not np.array_equal(draws[0], draws[2])
    again = CommsModel.from_scenario(scenario_from_mapping({**MINIMAL, 'comms': {'loss_probability': 0.3}}))
    assert np.array_equal(again.loss_draws(0, MessageKind.TRAJECTORY), draws[0])


def test_events_one_per_attempted_message_in_sender_major_order():
    positions = line_positions([-3000.0, 0.0, 1000.0, 2000.0, 12000.0])
    alive = np.array([True, True, True, False, True])
    m = model(loss=0.3)
    attempted = np.zeros((5, 5), dtype=bool)
    attempted[2, [0, 1, 4]] = True
    attempted[0, 3] = attempted[4, 2] = True
    for att in (None, attempted):
        d = m.deliver(17, MessageKind.REPORT, positions, alive, att)
        events = d.events()
        assert len(events) == d.attempted.sum() == (20 if att is None else 5)
        pairs = [(e.source_index, e.destination_index) for e in events]
        assert pairs == sorted(pairs)
        for e in events:
            assert isinstance(e, CommsEventRecord) and e.step_index == 17 and e.kind is MessageKind.REPORT
            assert e.reason == d.reason[e.source_index, e.destination_index] and isinstance(e.reason, DropReason)
            assert e.delivered == (e.reason == DropReason.DELIVERED) == d.delivered[e.source_index,
                                                                                      e.destination_index]
            assert e.distance_m == pytest.approx(math.dist(positions[e.source_index], positions[e.destination_index]))
    reasons = {e.reason for e in m.deliver(17, MessageKind.REPORT, positions, alive).events()}
    assert {DropReason.SILENT_ZONE, DropReason.RANGE, DropReason.NODE_DOWN} <= reasons


def test_results_are_read_only_and_attempted_is_copied():
    attempted = ~np.eye(5, dtype=bool)
    d = model().deliver(0, MessageKind.TRAJECTORY, line_positions([-3000, -2000, 1000, 2000, 3000]), ALL_UP,
                        attempted)
    attempted[0, 1] = False
    assert d.attempted[0, 1]
    for array in (d.attempted, d.delivered, d.reason, d.distance_m):
        with pytest.raises(ValueError):
            array[0, 0] = 1
    assert d.reason.dtype == np.uint8 and d.delivered.dtype == np.bool_ and d.distance_m.dtype == np.float64


@pytest.mark.parametrize('kwargs, name', [
    ({'positions_m': np.zeros((4, 2))}, 'positions_m'),
    ({'positions_m': np.zeros((5, 3))}, 'positions_m'),
    ({'positions_m': np.array([[0.0, np.nan]] + [[1.0, 1.0]] * 4)}, 'positions_m'),
    ({'positions_m': np.array([[0.0, np.inf]] + [[1.0, 1.0]] * 4)}, 'positions_m'),
    ({'alive': np.ones(4, dtype=bool)}, 'alive'),
    ({'alive': np.ones(5)}, 'alive'),
    ({'attempted': np.ones((5, 5), dtype=bool)}, 'attempted'),
    ({'attempted': np.zeros((5, 4), dtype=bool)}, 'attempted'),
    ({'attempted': np.zeros((5, 5))}, 'attempted'),
    ({'step_index': -1}, 'step_index'),
    ({'step_index': 1.5}, 'step_index'),
    ({'step_index': True}, 'step_index'),
    ({'step_index': 2**64}, 'step_index'),
    ({'kind': 3}, 'kind'),
    ({'kind': 'trajectory'}, 'kind'),
])
def test_bad_inputs_raise_value_error_naming_the_argument(kwargs, name):
    args = {'step_index': 1, 'kind': MessageKind.TRAJECTORY, 'positions_m': np.zeros((5, 2)), 'alive': ALL_UP,
            'attempted': None, **kwargs}
    with pytest.raises(ValueError, match=f'^{name}:'):
        model().deliver(**args)


def test_plain_ints_and_lists_are_accepted():
    m = model(loss=0.3)
    positions = line_positions([-3000.0, -2000.0, 1000.0, 2000.0, 3000.0])
    a = m.deliver(np.int64(4), 2, positions.tolist(), ALL_UP.tolist())
    b = m.deliver(4, MessageKind.REPORT, positions, ALL_UP)
    assert a.kind is MessageKind.REPORT and a.step_index == 4 and np.array_equal(a.reason, b.reason)


def test_bad_parameters():
    with pytest.raises(FieldError, match='^loss_probability:'):
        CommsParameters(loss_probability=1.0)
    with pytest.raises(FieldError, match='^range_limit_m:'):
        CommsParameters(range_limit_m=0.0)
    with pytest.raises(FieldError, match='^seed:'):
        CommsParameters(seed=-1)
    with pytest.raises(FieldError, match='^seed:'):
        CommsParameters(seed=2**64)
    assert CommsParameters(seed=2**64 - 1, silent_zones=[ZONE]).silent_zones == (ZONE,)
    with pytest.raises(ValueError, match='^n_gliders:'):
        CommsModel(CommsParameters(), 0)
    with pytest.raises(ValueError, match='^params:'):
        CommsModel(CommsConfig(), 3)
    with pytest.raises(ValueError, match='^seed_offset:'):
        derive_comms_seed(1, -1)


def test_per_call_time_is_small():
    """A figure, not a tight assertion (shared machines): 9000 steps x 3 kinds in the 5 s mission budget."""
    s = load_scenario(default_scenario_path())
    m = CommsModel.from_scenario(s)
    positions = s.formation_start_positions_m()
    m.deliver(0, MessageKind.TRAJECTORY, positions, ALL_UP)
    calls = 3000
    start = time.perf_counter()
    for k in range(calls // 3):
        for kind in MessageKind:
            m.deliver(k, kind, positions, ALL_UP)
    per_call_us = (time.perf_counter() - start) / calls * 1e6
    print(f'CommsModel.deliver, N = 5: {per_call_us:.1f} us per call')
    assert per_call_us < 500.0


# --- scenario fields -------------------------------------------------------------------------


def test_scenario_comms_and_leader_defaults():
    s = scenario_from_mapping(MINIMAL)
    assert s.comms == CommsConfig()
    c = s.comms
    assert (c.range_limit_m, c.loss_probability, c.silent_zone_blocks, c.seed_offset) == (8000.0, 0.0, True, 1)
    leader = s.controller.leader
    assert (leader.evaluation_period_s, leader.switch_margin, leader.min_tenure_s, leader.comm_window_s,
            leader.comm_recency_time_s, leader.report_timeout_s) == (3600.0, 0.05, 3600.0, 3600.0, 600.0, 1800.0)
    assert leader == LeaderParams()
    params = CommsParameters.from_scenario(s)
    assert params.silent_zones == s.silent_zones() and params.range_limit_m == 8000.0
    for name in scenario_names():
        shipped = load_scenario(default_scenario_path(name))
        assert shipped.comms == CommsConfig() and shipped.controller.leader == LeaderParams()
    s2 = scenario_from_mapping({**MINIMAL, 'comms': {'range_limit_m': float('inf'), 'loss_probability': 0.2,
                                                     'silent_zone_blocks': False, 'seed_offset': 0},
                                'controller': {'leader': {'switch_margin': 0, 'min_tenure_s': 0}}})
    assert math.isinf(s2.comms.range_limit_m) and s2.comms.seed_offset == 0 and not s2.comms.silent_zone_blocks
    assert s2.controller.leader.switch_margin == 0.0 and isinstance(s2.controller.leader.switch_margin, float)
    assert scenario_from_mapping(s2.to_mapping()) == s2


@pytest.mark.parametrize('mapping, path, value_text, allowed_text', [
    ({**MINIMAL, 'comms': {'loss_probability': 1.0}}, 'comms.loss_probability', '1.0', '>= 0 and < 1'),
    ({**MINIMAL, 'comms': {'loss_probability': -0.1}}, 'comms.loss_probability', '-0.1', '>= 0 and < 1'),
    ({**MINIMAL, 'comms': {'range_limit_m': 0}}, 'comms.range_limit_m', '0', '> 0 [m]'),
    ({**MINIMAL, 'comms': {'range_limit_m': float('nan')}}, 'comms.range_limit_m', 'nan', '.inf allowed'),
    ({**MINIMAL, 'comms': {'silent_zone_blocks': 1}}, 'comms.silent_zone_blocks', '1', 'true or false'),
    ({**MINIMAL, 'comms': {'seed_offset': -1}}, 'comms.seed_offset', '-1', 'integer >= 0'),
    ({**MINIMAL, 'comms': {'seed_offset': 1.0}}, 'comms.seed_offset', '1.0', 'integer >= 0'),
    ({**MINIMAL, 'comms': {'range_m': 5}}, 'comms.range_m', '5', 'range_limit_m'),
    ({**MINIMAL, 'comms': 3}, 'comms', '3', 'a mapping with keys range_limit_m'),
    ({**MINIMAL, 'controller': {'leader': {'evaluation_period_s': 0}}}, 'controller.leader.evaluation_period_s',
     '0', '> 0 [s]'),
    ({**MINIMAL, 'controller': {'leader': {'switch_margin': 1.5}}}, 'controller.leader.switch_margin', '1.5',
     '>= 0 and <= 1'),
    ({**MINIMAL, 'controller': {'leader': {'min_tenure_s': -1}}}, 'controller.leader.min_tenure_s', '-1',
     '>= 0 [s]'),
    ({**MINIMAL, 'controller': {'leader': {'comm_window_s': 0}}}, 'controller.leader.comm_window_s', '0', '> 0'),
    ({**MINIMAL, 'controller': {'leader': {'comm_recency_time_s': -5}}}, 'controller.leader.comm_recency_time_s',
     '-5', '> 0'),
    ({**MINIMAL, 'controller': {'leader': {'report_timeout_s': float('inf')}}},
     'controller.leader.report_timeout_s', 'inf', 'finite'),
])
def test_bad_comms_and_leader_fields_name_path_value_and_allowed(mapping, path, value_text, allowed_text):
    with pytest.raises(ScenarioError) as err:
        scenario_from_mapping(mapping)
    message = str(err.value)
    assert err.value.path == path and message.startswith(path + ':'), message
    assert value_text in message and allowed_text in message, message
