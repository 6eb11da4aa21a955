"""Leader scoring (Eqs. 44-47) and election (triggers, hysteresis) against hand-computed oracles.

Unless a test says otherwise: w = (0.4, 0.35, 0.25), E_th = 0.3, P_th = 0.6, sigma_p = 500 m,
Ts = 10 s, evaluation period 3600 s = 360 steps, tenure 3600 s = 360 steps, switch margin 0.05,
report timeout 1800 s = 180 steps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from glider_leader.election import (
    AuthoritySwitch, GliderReport, LeaderConfig, LeaderElection, Trigger, formation_center, position_match,
    score_candidates, select_winner,
)

CFG = LeaderConfig()


def reports_at(k, positions, energies, made_at=None):
    """Reports of every glider; made_at[i] (default k) is the step glider i's newest report was made."""
    made_at = [k] * len(positions) if made_at is None else made_at
    return [GliderReport(i, int(s), float(x), float(y), float(e))
            for i, ((x, y), e, s) in enumerate(zip(positions, energies, made_at))]


class Fleet:
    """Drives a LeaderElection with fresh reports by default; records every evaluation."""

    def __init__(self, positions, energies, comm, initial_leader=0, config=CFG):
        self.positions = list(positions)
        self.energies = list(energies)
        self.comm = np.asarray(comm, dtype=float)
        self.n = len(self.positions)
        self.election = LeaderElection(config, self.n, initial_leader)
        self.made_at = [None] * self.n          # None: report fresh at every step
        self.silent = np.zeros(self.n, dtype=bool)
        self.evaluations = []
        self.last = None

    def run(self, start, stop):
        for k in range(start, stop):
            made = [k if m is None else m for m in self.made_at]
            out = self.election.step(k, 10.0 * k, reports_at(k, self.positions, self.energies, made),
                                     self.comm, self.silent)
            if out.evaluation is not None:
                self.evaluations.append(out.evaluation)
            self.last = out
        return self.last

    def eval_steps(self):
        return [(e.step_index, e.trigger) for e in self.evaluations]


# ---------------------------------------------------------------- Eq. 45


def test_position_match_hand_values():
    s = 500.0
    assert position_match(0.0, s) == 1.0
    assert position_match(s, s) == pytest.approx(math.exp(-0.5))            # 0.60653
    assert position_match(s, s) == pytest.approx(0.60653066, rel=1e-8)
    assert position_match(2 * s, s) == pytest.approx(0.135335283, rel=1e-8)  # exp(-2)
    assert position_match(s * math.sqrt(2 * math.log(2)), s) == pytest.approx(0.5)
    # 300 m at sigma 500: exp(-90000 / 500000) = exp(-0.18) = 0.83527.
    assert position_match(300.0, s) == pytest.approx(0.83527021, rel=1e-8)
    np.testing.assert_allclose(position_match(np.array([0.0, 500.0, 1000.0]), s),
                               [1.0, 0.606530660, 0.135335283], rtol=1e-8)
    # P_th = 0.6 is reached at d = sigma sqrt(-2 ln 0.6) = 505.38 m: d = sigma passes, 506 m fails.
    assert position_match(505.0, s) >= 0.6 > position_match(506.0, s)
    with pytest.raises(ValueError):
        position_match(1.0, 0.0)


# ---------------------------------------------------------------- Eqs. 44, 46, 47


def test_screening_on_a_hand_built_table():
    k = 1000
    positions = [(0, 0), (600, 0), (-300, 300), (-300, -300), (0, 100)]
    energies = [0.29, 0.9, 0.3, 0.7, 1.0]
    made = [k, k, k, k, k - 181]          # glider 4: 1810 s old > 1800 s -> unreachable
    reports = reports_at(k, positions, energies, made) + [None]   # glider 5: never heard
    comm = np.array([0.9, 0.9, 0.5, 0.8, 0.9, 0.0])
    center, rows = score_candidates(CFG, k, reports, comm)
    # p_center = mean of the reachable 0..3 = ((0+600-300-300)/4, (0+0+300-300)/4) = (0, 0);
    # glider 4's stale fix does not count.
    np.testing.assert_allclose(center, [0.0, 0.0])
    # glider 0: d 0, P 1, energy 0.29 < 0.3            -> energy-ineligible
    # glider 1: d 600, P exp(-0.72) = 0.48675 < 0.6    -> position-ineligible
    # glider 2: d 424.26, P exp(-0.36) = 0.69768, energy exactly 0.3 (>= E_th) -> eligible
    # glider 3: d 424.26, P 0.69768, energy 0.7        -> eligible
    # glider 4: d 100, P exp(-0.02) = 0.98020, energy 1, but unreachable -> ineligible
    # glider 5: never heard: NaN values, every test False
    assert [r.energy_eligible for r in rows] == [False, True, True, True, True, False]
    assert [r.position_eligible for r in rows] == [True, False, True, True, True, False]
    assert [r.reachable for r in rows] == [True, True, True, True, False, False]
    assert [r.eligible for r in rows] == [False, False, True, True, False, False]
    np.testing.assert_allclose([r.position_match for r in rows[:5]],
                               [1.0, 0.48675226, 0.69767633, 0.69767633, 0.98019867], rtol=1e-7)
    assert math.isnan(rows[5].energy_fraction) and math.isnan(rows[5].distance_to_center_m)
    # Normalised over {2, 3}: E 0.3/0.7 = 0.428571 and 1; P equal -> 1, 1; C 0.5/0.8 = 0.625 and 1.
    # J(2) = 0.4*0.428571 + 0.35*1 + 0.25*0.625 = 0.171429 + 0.35 + 0.15625 = 0.677679; J(3) = 1.
    assert rows[2].score == pytest.approx(0.6776786, rel=1e-6)
    assert rows[3].score == pytest.approx(1.0)
    for r in (rows[0], rows[1], rows[4], rows[5]):
        assert (r.score, r.energy_normalized, r.position_normalized, r.comm_normalized) == (0.0, 0.0, 0.0, 0.0)
    assert select_winner(rows) == 3


def test_score_table_of_five_gliders_by_hand():
    k = 1000
    positions = [(0, 0), (400, 0), (-400, 0), (0, 900), (0, -5000)]
    energies = [0.5, 0.8, 0.2, 0.9, 0.95]
    comm = np.array([0.9, 0.45, 0.8, 1.0, 0.0])
    made = [k, k, k, k, k - 200]                     # glider 4 unheard for 2000 s
    center, rows = score_candidates(CFG, k, reports_at(k, positions, energies, made), comm)
    # p_center over the reachable 0..3: ((0+400-400+0)/4, (0+0+0+900)/4) = (0, 225).
    # (With glider 4's stale fix it would be (0, -820): excluding it matters.)
    np.testing.assert_allclose(center, [0.0, 225.0])
    # d: g0 225; g1, g2 sqrt(400^2 + 225^2) = sqrt(210625) = 458.939; g3 675; g4 5225.
    np.testing.assert_allclose([r.distance_to_center_m for r in rows],
                               [225.0, 458.9389, 458.9389, 675.0, 5225.0], rtol=1e-6)
    # P = exp(-d^2 / 500000): g0 exp(-0.10125) = 0.903707; g1, g2 exp(-0.42125) = 0.656226;
    # g3 exp(-0.91125) = 0.402021 (< 0.6); g4 exp(-54.6) ~ 0.
    np.testing.assert_allclose([r.position_match for r in rows[:4]],
                               [0.903707, 0.656226, 0.656226, 0.402021], rtol=1e-5)
    # Screening: g2 energy 0.2 < 0.3; g3 position; g4 unreachable (and position). Candidates {0, 1}.
    assert [r.eligible for r in rows] == [True, True, False, False, False]
    # Normalised over {0, 1}:
    #   E_bar: 0.5/0.8 = 0.625, 0.8/0.8 = 1
    #   P_bar: 0.903707/0.903707 = 1, 0.656226/0.903707 = exp(-0.32) = 0.726149
    #   C_bar: 0.9/0.9 = 1, 0.45/0.9 = 0.5
    np.testing.assert_allclose([rows[0].energy_normalized, rows[1].energy_normalized], [0.625, 1.0])
    np.testing.assert_allclose([rows[0].position_normalized, rows[1].position_normalized], [1.0, 0.726149], rtol=1e-6)
    np.testing.assert_allclose([rows[0].comm_normalized, rows[1].comm_normalized], [1.0, 0.5])
    # J(0) = 0.4*0.625 + 0.35*1 + 0.25*1 = 0.25 + 0.35 + 0.25 = 0.85
    # J(1) = 0.4*1 + 0.35*0.726149 + 0.25*0.5 = 0.4 + 0.254152 + 0.125 = 0.779152
    assert rows[0].score == pytest.approx(0.85, rel=1e-12)
    assert rows[1].score == pytest.approx(0.779152, rel=1e-6)
    assert [r.score for r in rows[2:]] == [0.0, 0.0, 0.0]
    assert select_winner(rows) == 0
    assert [r.glider_index for r in rows] == [0, 1, 2, 3, 4]
    assert [r.comm_quality for r in rows] == [0.9, 0.45, 0.8, 1.0, 0.0]


def test_v_formation_eligibility_by_position():
    # 5 gliders at V slots, 400 m spacing: apex (0, 0), (-400, +-400), (-800, +-800); sigma_p 500 m.
    # p_center = ((0 - 400 - 400 - 800 - 800)/5, 0) = (-480, 0).
    #   apex:        d^2 = 480^2 = 230400            P = exp(-230400/500000) = exp(-0.4608) = 0.63078 >= 0.6
    #   inner pair:  d^2 = 80^2 + 400^2 = 166400     P = exp(-0.3328) = 0.71691 >= 0.6
    #   outer pair:  d^2 = 320^2 + 800^2 = 742400    P = exp(-1.4848) = 0.22655 <  0.6
    # So the apex and the inner pair are eligible by position, the outer pair not.
    positions = [(0, 0), (-400, 400), (-400, -400), (-800, 800), (-800, -800)]
    center, rows = score_candidates(CFG, 0, reports_at(0, positions, [0.8] * 5), np.ones(5))
    np.testing.assert_allclose(center, [-480.0, 0.0])
    np.testing.assert_allclose([r.position_match for r in rows],
                               [0.630779, 0.716914, 0.716914, 0.226548, 0.226548], rtol=1e-5)
    assert [r.position_eligible for r in rows] == [True, True, True, False, False]
    # Among the three, the inner pair has the best position, tied: the lowest index (1) wins.
    assert rows[1].score == rows[2].score > rows[0].score
    assert select_winner(rows) == 1


def test_normalisation_when_an_indicator_is_zero_for_every_candidate():
    # Both candidates have C_comm = 0: the indicator cannot tell them apart, so C_bar = 1 for both.
    _, rows = score_candidates(CFG, 0, reports_at(0, [(-100, 0), (100, 0)], [0.6, 0.8]), np.zeros(2))
    assert [r.comm_normalized for r in rows] == [1.0, 1.0]
    # E_bar 0.75, 1; P_bar 1, 1: J = 0.4*0.75 + 0.35 + 0.25 = 0.9 and 1.0.
    assert rows[0].score == pytest.approx(0.9) and rows[1].score == pytest.approx(1.0)


def test_formation_center_fallbacks():
    stale = [GliderReport(0, 0, 100.0, 0.0, 0.5), GliderReport(1, 0, 300.0, 200.0, 0.5), None]
    np.testing.assert_allclose(formation_center(stale, np.array([False, False, False])), [200.0, 100.0])
    np.testing.assert_allclose(formation_center(stale, np.array([False, True, False])), [300.0, 200.0])
    assert np.isnan(formation_center([None, None], np.array([False, False]))).all()


# ---------------------------------------------------------------- the election


def symmetric_pair(comm_leader, comm_challenger, config=CFG, leader=0):
    """Two gliders 100 m either side of the centre with equal energy: E_bar = P_bar = 1 for both,
    so J = 0.75 + 0.25 C_bar and the score gap is 0.25 (1 - c_low / c_high)."""
    comm = [comm_leader, comm_challenger] if leader == 0 else [comm_challenger, comm_leader]
    return Fleet([(-100, 0), (100, 0)], [0.8, 0.8], comm, initial_leader=leader, config=config)


def test_initial_evaluation_keeps_an_eligible_initial_leader():
    # Glider 1 is better by 0.1 (C 1.0 against 0.6), but the mission's leader is kept at step 0.
    fleet = symmetric_pair(0.6, 1.0)
    out = fleet.run(0, 1)
    e = out.evaluation
    assert e.trigger is Trigger.INITIAL and e.step_index == 0 and e.evaluation_index == 0
    assert (e.previous_leader, e.leader, e.switched, e.no_eligible_candidate) == (0, 0, False, False)
    assert out.authority is None
    assert "kept the initial leader glider 0" in e.reason and "best candidate is glider 1" in e.reason


def test_initial_evaluation_replaces_an_ineligible_initial_leader():
    # Four gliders on a circle of 100 m; the initial leader 3 has 10 % battery. 0, 1, 2 tie: 0 wins.
    fleet = Fleet([(100, 0), (-100, 0), (0, 100), (0, -100)], [0.8, 0.8, 0.8, 0.1], np.ones(4), initial_leader=3)
    out = fleet.run(0, 1)
    e = out.evaluation
    assert e.trigger is Trigger.INITIAL and (e.previous_leader, e.leader, e.switched) == (3, 0, True)
    assert out.authority == AuthoritySwitch(from_leader=3, to_leader=0, start_step=0, alpha=CFG.alpha)
    assert "energy 0.100 < E_th 0.3" in e.reason
    assert fleet.election.leader_index == 0


def test_no_flapping_on_a_constant_tie():
    # Four gliders with identical scores (J = 1 each) over ten periodic evaluations, even with no margin
    # and no tenure: the leader (index 3, the one a lowest-index tie-break would not pick) never changes.
    config = LeaderConfig(switch_margin=0.0, min_tenure_s=0.0)
    fleet = Fleet([(100, 0), (-100, 0), (0, 100), (0, -100)], [0.8] * 4, np.ones(4), initial_leader=3,
                  config=config)
    fleet.run(0, 3601)
    assert fleet.eval_steps() == [(0, Trigger.INITIAL)] + [(360 * j, Trigger.PERIODIC) for j in range(1, 11)]
    assert all(e.leader == 3 and not e.switched for e in fleet.evaluations)
    assert all(c.score == 1.0 for e in fleet.evaluations for c in e.candidates)
    assert fleet.last.authority is None


def test_hysteresis_small_gain_does_not_switch():
    # C 0.96 against 1.0: J(leader) = 0.75 + 0.25*0.96 = 0.99, J(challenger) = 1.0, gap 0.01 < 0.05.
    fleet = symmetric_pair(0.96, 1.0)
    fleet.run(0, 7201)
    periodic = [e for e in fleet.evaluations if e.trigger is Trigger.PERIODIC]
    assert [e.step_index for e in periodic] == [360 * j for j in range(1, 21)]
    assert all(e.leader == 0 and not e.switched for e in periodic)
    assert periodic[0].candidates[0].score == pytest.approx(0.99)
    assert "+0.010" in periodic[0].reason and "not more than the switch margin 0.05" in periodic[0].reason


def test_hysteresis_large_gain_switches_after_the_tenure():
    # C 0.6 against 1.0: J(leader) = 0.75 + 0.15 = 0.9, J(challenger) = 1.0, gap 0.1 > 0.05.
    # With min_tenure 7200 s (720 steps), the periodic evaluation at 360 keeps the leader; at 720 it switches.
    fleet = symmetric_pair(0.6, 1.0, config=LeaderConfig(min_tenure_s=7200.0))
    fleet.run(0, 1081)
    e360, e720, e1080 = (e for e in fleet.evaluations if e.trigger is Trigger.PERIODIC)
    assert e360.step_index == 360 and e360.leader == 0 and not e360.switched
    assert "tenure 3600 s is below min_tenure_s 7200 s" in e360.reason
    assert e720.step_index == 720 and (e720.previous_leader, e720.leader, e720.switched) == (0, 1, True)
    assert "switched to glider 1" in e720.reason and "+0.100" in e720.reason
    assert fleet.last.authority == AuthoritySwitch(0, 1, 720, CFG.alpha)
    # The new leader is the best now: kept at 1080.
    assert e1080.leader == 1 and not e1080.switched
    assert fleet.election.tenure_start_step == 720


def test_default_tenure_allows_the_first_periodic_switch():
    # Tenure 3600 s counts from the first step, so the periodic evaluation at 360 (3600 s) may switch.
    fleet = symmetric_pair(0.6, 1.0)
    fleet.run(0, 361)
    assert fleet.evaluations[-1].step_index == 360 and fleet.evaluations[-1].switched


def test_ineligible_leader_is_replaced_at_once_despite_the_tenure():
    fleet = symmetric_pair(1.0, 1.0, config=LeaderConfig(min_tenure_s=36000.0))
    fleet.energies = [0.8, 0.7]
    fleet.run(0, 300)
    fleet.energies = [0.25, 0.7]               # the leader's battery falls below E_th
    fleet.run(300, 361)
    e = fleet.evaluations[-1]
    assert e.trigger is Trigger.PERIODIC and e.step_index == 360
    assert (e.previous_leader, e.leader, e.switched) == (0, 1, True)
    assert "glider 0 is not eligible (energy 0.250 < E_th 0.3); replaced at once by glider 1" in e.reason


def test_no_eligible_candidate_keeps_the_leader_and_says_so():
    fleet = symmetric_pair(1.0, 1.0)
    fleet.run(0, 100)
    fleet.energies = [0.2, 0.1]
    out = fleet.run(100, 361)
    e = out.evaluation
    assert e.trigger is Trigger.PERIODIC
    assert (e.leader, e.switched, e.no_eligible_candidate) == (0, False, True)
    assert e.reason.startswith("periodic evaluation at step 360: no eligible candidate (")
    assert "glider 0: energy 0.200 < E_th 0.3" in e.reason and "glider 1: energy 0.100 < E_th 0.3" in e.reason
    assert e.reason.endswith("kept glider 0")
    assert all(c.score == 0.0 for c in e.candidates)
    assert out.leader_index == 0


def test_silent_zone_exit_fires_once_at_the_first_all_fresh_step():
    fleet = Fleet([(0, 0), (100, 0), (-100, 0)], [0.8, 0.8, 0.8], np.ones(3))
    fleet.run(0, 100)
    # Blackout 1: glider 2's newest report (made at step 100) puts it in a silent zone; no news until 150.
    fleet.made_at[2] = 100
    fleet.silent[2] = True
    fleet.run(100, 150)
    fleet.made_at[2] = None
    fleet.silent[2] = False
    fleet.run(150, 200)
    # Single lost messages (age 1) are not a blackout: no evaluation at 201 or 231.
    for k in (200, 230):
        fleet.made_at[1] = k - 1
        fleet.run(k, k + 1)
        fleet.made_at[1] = None
        fleet.run(k + 1, k + 30)
    fleet.run(260, 300)
    # Blackout 2, by staleness only (no silent flag): gliders 1 and 2 unheard from step 300 (last report 299);
    # they become unreachable at step 480 (age 181 > 180) and report again from 500.
    fleet.made_at[1] = fleet.made_at[2] = 299
    fleet.run(300, 500)
    fleet.made_at[1] = fleet.made_at[2] = None
    fleet.run(500, 520)
    assert fleet.eval_steps() == [(0, Trigger.INITIAL), (150, Trigger.SILENT_ZONE_EXIT),
                                  (500, Trigger.SILENT_ZONE_EXIT)]
    # The exit evaluation reset the period: the next periodic one is 360 steps after 500.
    fleet.run(520, 861)
    assert fleet.eval_steps()[-1] == (860, Trigger.PERIODIC) and len(fleet.evaluations) == 4


def test_silent_zone_exit_with_one_step_delivery_latency():
    # The mission engine evaluates step k on what was delivered up to k - 1: reports are at best 1 step old.
    # Step 0: nobody heard yet -> INITIAL keeps glider 0 (no eligible candidate); that does not arm the exit.
    # Glider 2's last report before its blackout is made at step 49; it is unreachable from 49 + 181 = 230
    # (arming the exit); it reports again at step 300 (seen from 301). At 301 glider 1's newest report is
    # 2 steps old (a lost message), so the exit evaluation waits for 302, where every report is 1 step old.
    election = LeaderElection(CFG, 3, 0)
    positions = [(0.0, 0.0), (100.0, 0.0), (-100.0, 0.0)]

    def made(k, i):
        if i == 2 and 50 <= k <= 300:
            return 49
        if i == 1 and k == 301:
            return 299
        return k - 1

    evaluations = []
    for k in range(0, 400):
        reports = [None] * 3 if k == 0 else [GliderReport(i, made(k, i), *positions[i], 0.8) for i in range(3)]
        out = election.step(k, 10.0 * k, reports, np.ones(3), np.zeros(3, dtype=bool))
        if out.evaluation is not None:
            evaluations.append(out.evaluation)
    assert [(e.step_index, e.trigger) for e in evaluations] == [(0, Trigger.INITIAL), (302, Trigger.SILENT_ZONE_EXIT)]
    first = evaluations[0]
    assert first.no_eligible_candidate and first.leader == 0 and "glider 0: never heard" in first.reason
    assert np.isnan(first.formation_center_m).all()


def test_silent_zone_exit_switches_without_tenure_but_with_margin():
    # Tenure 10 h: only the exit evaluation (not the periodic) can switch at step 200.
    fleet = symmetric_pair(0.6, 1.0, config=LeaderConfig(min_tenure_s=36000.0))
    fleet.run(0, 100)
    fleet.made_at[1] = 100
    fleet.silent[1] = True
    fleet.run(100, 200)
    fleet.made_at[1] = None
    fleet.silent[1] = False
    out = fleet.run(200, 201)
    e = out.evaluation
    assert e.trigger is Trigger.SILENT_ZONE_EXIT and e.switched and e.leader == 1
    assert out.authority.start_step == 200


def test_leader_lost_replaces_the_leader():
    # Leader 0 unheard from step 10 (last report 9); its report is 180 steps old at 189 (still reachable)
    # and 181 steps (1810 s > 1800 s) at 190: LEADER_LOST at 190. Glider 2 has more energy than 1.
    fleet = Fleet([(0, 0), (100, 0), (-100, 0)], [0.8, 0.8, 0.9], np.ones(3))
    fleet.run(0, 10)
    fleet.made_at[0] = 9
    fleet.run(10, 190)
    assert fleet.eval_steps() == [(0, Trigger.INITIAL)]
    out = fleet.run(190, 191)
    e = out.evaluation
    assert e.trigger is Trigger.LEADER_LOST
    assert (e.previous_leader, e.leader, e.switched) == (0, 2, True)
    assert "newest report 1810 s old > report_timeout_s 1800 s" in e.reason
    # p_center over the reachable 1 and 2: (0, 0).
    np.testing.assert_allclose(e.formation_center_m, [0.0, 0.0])
    assert out.authority == AuthoritySwitch(0, 2, 190, CFG.alpha)
    fleet.run(191, 300)
    assert len(fleet.evaluations) == 2


def test_leader_lost_with_nobody_to_take_over_then_a_candidate_returns():
    fleet = Fleet([(0, 0), (100, 0), (-100, 0)], [0.8, 0.8, 0.8], np.ones(3))
    fleet.run(0, 10)
    fleet.made_at = [9, 9, 9]
    fleet.run(10, 250)
    lost = fleet.evaluations[-1]
    assert (lost.step_index, lost.trigger, lost.no_eligible_candidate, lost.leader) == (190, Trigger.LEADER_LOST,
                                                                                      True, 0)
    assert "no eligible candidate" in lost.reason and "unreachable" in lost.reason
    assert len(fleet.evaluations) == 2            # not re-announced at every step of the loss
    fleet.made_at[1] = None                        # glider 1 reports again from step 250
    out = fleet.run(250, 251)
    e = out.evaluation
    assert e.trigger is Trigger.LEADER_LOST and (e.leader, e.switched) == (1, True)
    # Only glider 1 is reachable: p_center is its own fix, P = 1.
    np.testing.assert_allclose(e.formation_center_m, [100.0, 0.0])
    assert e.candidates[1].position_match == 1.0


def test_a_leader_silent_by_design_is_not_lost():
    # Leader 0's newest report (step 10) says it is entering a silent zone: no LEADER_LOST when it
    # goes stale, and no periodic evaluation while it is silent (the one due at 360 waits); at its
    # first fresh report (step 500) the SILENT_ZONE_EXIT evaluation runs and keeps it (eligible,
    # and glider 2 does not beat it by the margin, see the scores below).
    fleet = Fleet([(0, 0), (100, 0), (-100, 0)], [0.8, 0.8, 0.9], np.ones(3))
    fleet.run(0, 10)
    fleet.made_at[0] = 10
    fleet.silent[0] = True
    fleet.run(10, 500)
    assert fleet.eval_steps() == [(0, Trigger.INITIAL)]
    fleet.made_at[0] = None
    fleet.silent[0] = False
    fleet.run(500, 501)
    assert fleet.eval_steps() == [(0, Trigger.INITIAL), (500, Trigger.SILENT_ZONE_EXIT)]
    # Centre (0, 0): every match 1 except the outer two at 100 m (exp(-0.02) = 0.9802). Energies
    # normalised by the best 0.9: 0.889, 0.889, 1; positions by 1: 1, 0.9802, 0.9802; comm 1.
    # J = 0.4 E + 0.35 P + 0.25 C: glider 0 0.3556 + 0.35 + 0.25 = 0.9556, glider 2
    # 0.4 + 0.3431 + 0.25 = 0.9931: +0.0375, below the 0.05 margin, so glider 0 stays.
    last = fleet.evaluations[-1]
    assert last.candidates[0].score == pytest.approx(0.9556, abs=1e-4)
    assert last.candidates[2].score == pytest.approx(0.9931, abs=1e-4)
    assert last.leader == 0 and not last.switched


def test_manual_evaluation_applies_the_margin_but_not_the_tenure():
    small = symmetric_pair(0.96, 1.0, config=LeaderConfig(min_tenure_s=36000.0))
    small.run(0, 50)
    small.election.request_evaluation()
    small.run(50, 52)
    assert small.eval_steps() == [(0, Trigger.INITIAL), (50, Trigger.MANUAL)]
    assert not small.evaluations[-1].switched
    large = symmetric_pair(0.6, 1.0, config=LeaderConfig(min_tenure_s=36000.0))
    large.run(0, 50)
    large.election.request_evaluation()
    large.run(50, 52)
    assert large.evaluations[-1].trigger is Trigger.MANUAL and large.evaluations[-1].leader == 1
    # The period restarts at the manual evaluation: next periodic at 50 + 360.
    large.run(52, 411)
    assert large.eval_steps()[-1] == (410, Trigger.PERIODIC)


def test_evaluation_indices_count_and_rows_are_in_order():
    fleet = Fleet([(0, 0), (100, 0), (-100, 0)], [0.8, 0.8, 0.8], np.ones(3))
    fleet.run(0, 1081)
    assert [e.evaluation_index for e in fleet.evaluations] == [0, 1, 2, 3]
    assert [e.t_s for e in fleet.evaluations] == [0.0, 3600.0, 7200.0, 10800.0]
    for e in fleet.evaluations:
        assert [c.glider_index for c in e.candidates] == [0, 1, 2]
        assert e.formation_center_m.shape == (2,)
    assert fleet.election.last_evaluation is fleet.evaluations[-1]


def test_deterministic():
    def history():
        fleet = Fleet([(0, 0), (300, 100), (-200, -50), (50, 400)], [0.9, 0.8, 0.7, 0.6],
                      [0.5, 1.0, 0.9, 0.7], initial_leader=3)
        out = []
        for k in range(0, 2000, 100):
            fleet.energies = [max(0.0, e - 0.02 * (i + 1)) for i, e in enumerate(fleet.energies)]
            fleet.run(k, k + 100)
        for e in fleet.evaluations:
            out.append((e.step_index, e.trigger, e.leader, e.reason, tuple(c.score for c in e.candidates)))
        return out

    first = history()
    assert first == history()
    assert len({leader for _, _, leader, _, _ in first}) > 1    # the case is not vacuous: it switches


def test_step_input_checks():
    election = LeaderElection(CFG, 2, 0)
    good = reports_at(5, [(0, 0), (1, 1)], [0.5, 0.5])
    with pytest.raises(ValueError, match="1 reports, expected 2"):
        election.step(5, 50.0, good[:1], np.ones(2), np.zeros(2, bool))
    with pytest.raises(ValueError, match=r"reports\[1\].glider_index"):
        election.step(5, 50.0, [good[0], good[0]], np.ones(2), np.zeros(2, bool))
    with pytest.raises(ValueError, match="after step_index 4"):
        election.step(4, 40.0, good, np.ones(2), np.zeros(2, bool))
    with pytest.raises(ValueError, match="comm_quality"):
        election.step(5, 50.0, good, np.array([1.0, 1.5]), np.zeros(2, bool))
    with pytest.raises(ValueError, match="silent"):
        election.step(5, 50.0, good, np.ones(2), np.zeros(3, bool))
    election.step(5, 50.0, good, np.ones(2), np.zeros(2, bool))
    with pytest.raises(ValueError, match="not after the previous step 5"):
        election.step(5, 50.0, good, np.ones(2), np.zeros(2, bool))
    with pytest.raises(ValueError, match="initial_leader"):
        LeaderElection(CFG, 3, 3)
    with pytest.raises(ValueError, match="battery_fraction"):
        GliderReport(0, 0, 0.0, 0.0, 1.2)


def test_resume_after_a_restart_continues_as_if_never_stopped():
    # An uninterrupted evaluator: evaluations at 0 (INITIAL), 360, 720, 1080 (PERIODIC, 1 h).
    positions, energies, comm = [(0, 0), (100, 0), (-100, 0)], [0.5, 0.9, 0.7], np.ones(3)
    whole = Fleet(positions, energies, comm, initial_leader=0)
    whole.run(0, 1081)
    # A restarted one knows only the newest announcement (the one of step 360) and flies on from 401.
    before = [e for e in whole.evaluations if e.step_index <= 400]
    newest = before[-1]
    restarted = Fleet(positions, energies, comm, initial_leader=0)
    restarted.election.resume(newest.leader, newest.evaluation_index, newest.step_index)
    assert restarted.election.leader_index == newest.leader and restarted.election.last_step == newest.step_index
    restarted.run(401, 1081)
    after = [e for e in whole.evaluations if e.step_index > 400]
    assert [(e.step_index, e.trigger, e.evaluation_index, e.leader) for e in restarted.evaluations] == \
        [(e.step_index, e.trigger, e.evaluation_index, e.leader) for e in after]
    assert all(e.trigger != Trigger.INITIAL for e in restarted.evaluations)
    assert [e.evaluation_index for e in restarted.evaluations] == [2, 3]


def test_resume_input_checks_and_no_step_into_the_past():
    election = LeaderElection(CFG, 3, 0)
    for args, needle in (((3, 0, 0), "leader_index"), ((0, -1, 0), "last_evaluation_index"),
                         ((0, 0, -5), "last_evaluation_step"), ((0, 1.5, 0), "last_evaluation_index")):
        with pytest.raises(ValueError, match=needle):
            election.resume(*args)
    election.resume(2, 4, 500)
    with pytest.raises(ValueError, match="not after the previous step 500"):
        election.step(500, 5000.0, reports_at(500, [(0, 0)] * 3, [0.5] * 3), np.ones(3), np.zeros(3, dtype=bool))
