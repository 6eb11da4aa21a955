"""The lockstep rules of the nodes (glider_ros.lockstep), case by case, without ROS.

The oracles are the message sequences written out by hand: which step runs with which
messages, for a normal run in every arrival order and for the restart shapes the
multi-process tests produce (tests/test_fault_*.py).
"""

import random

import pytest

from glider_ros.lockstep import Resync, StepPairing, StepTimer

BOTH = (Resync.NEWEST_CURRENT, Resync.FIRST_COMPLETE)


def _ran(pairing, out):
    return [(p.step_index, p.current, p.previous, p.resynced) for p in out]


def _merged(rng, steps):
    """One random interleaving of the two in-order streams: fixes 0..steps-1 and inboxes
    0..steps-2, where inbox k exists only after fix k (the channel delivers after the step)."""
    events, next_fix, next_inbox = [], 0, 0
    while next_fix < steps or next_inbox < steps - 1:
        can_inbox = next_inbox < min(next_fix, steps - 1)
        if next_fix < steps and (not can_inbox or rng.random() < 0.5):
            events.append(("fix", next_fix))
            next_fix += 1
        else:
            events.append(("inbox", next_inbox))
            next_inbox += 1
    return events


@pytest.mark.parametrize("rule", BOTH)
def test_a_run_without_restarts_runs_every_step_once_with_the_batch_before_in_any_arrival_order(rule):
    rng = random.Random(7)
    expected = [(0, "fix0", None, False)] + [(k, f"fix{k}", f"inbox{k - 1}", False) for k in range(1, 12)]
    for _ in range(200):
        pairing = StepPairing(rule)
        ran = []
        for kind, k in _merged(rng, 12):
            if kind == "fix":
                pairing.offer_current(k, f"fix{k}")
            else:
                pairing.offer_previous(k, f"inbox{k}")
            ran += _ran(pairing, pairing.pop_ready())
        assert ran == expected
        assert pairing.resyncs == 0


@pytest.mark.parametrize("rule", BOTH)
def test_a_step_waits_for_the_batch_before_and_resent_or_stale_messages_change_nothing(rule):
    pairing = StepPairing(rule)
    pairing.offer_current(0, "fix0")
    assert _ran(pairing, pairing.pop_ready()) == [(0, "fix0", None, False)]
    pairing.offer_current(1, "fix1")
    assert pairing.pop_ready() == []
    assert pairing.waiting_for() == (False, True)
    pairing.offer_current(0, "fix0 again")  # a re-send of a step already run
    pairing.offer_current(1, "fix1 again")  # a re-send of the step waiting
    assert pairing.held() == ([1], [])
    pairing.offer_previous(0, "inbox0")
    assert _ran(pairing, pairing.pop_ready()) == [(1, "fix1 again", "inbox0", False)]
    pairing.offer_previous(0, "inbox0 again")
    assert pairing.held() == ([], [])
    assert pairing.waiting_for() == (True, True)  # step 2: its fix and batch 1


def test_controller_restarted_mid_mission_starts_at_the_oldest_replayed_fix_without_a_batch():
    pairing = StepPairing(Resync.NEWEST_CURRENT)
    for k in (5, 6, 7):
        pairing.offer_current(k, f"fix{k}")
    for k in (3, 4, 5, 6):
        pairing.offer_previous(k, f"inbox{k}")
    assert _ran(pairing, pairing.pop_ready()) == [(5, "fix5", None, True), (6, "fix6", "inbox5", False),
                                                  (7, "fix7", "inbox6", False)]
    assert pairing.resyncs == 0


def test_controller_gives_up_a_lost_fix_and_starts_again_from_the_newest():
    pairing = StepPairing(Resync.NEWEST_CURRENT)
    for k in (5, 8):
        pairing.offer_current(k, f"fix{k}")
    for k in (5, 6, 7):
        pairing.offer_previous(k, f"inbox{k}")
    # Fix 6 will never come (fix 8 is here and each stream is in order): from fix 8 on.
    assert _ran(pairing, pairing.pop_ready()) == [(5, "fix5", None, True), (8, "fix8", None, True)]
    assert pairing.resyncs == 1
    pairing.offer_current(9, "fix9")
    assert pairing.pop_ready() == []
    pairing.offer_previous(8, "inbox8")
    assert _ran(pairing, pairing.pop_ready()) == [(9, "fix9", "inbox8", False)]


def test_controller_gives_up_a_lost_batch_only_once_a_later_batch_shows_the_channel_moved_on():
    pairing = StepPairing(Resync.NEWEST_CURRENT)
    for k in (5, 6, 7):
        pairing.offer_current(k, f"fix{k}")
    assert [p.step_index for p in pairing.pop_ready()] == [5]
    assert pairing.pop_ready() == []  # batch 5 missing, nothing says it is lost: wait
    pairing.offer_previous(6, "inbox6")  # batch 5 skipped: it is lost
    assert _ran(pairing, pairing.pop_ready()) == [(7, "fix7", None, True)]


def test_evaluator_restarted_mid_mission_starts_at_the_first_step_whose_batch_before_is_held():
    pairing = StepPairing(Resync.FIRST_COMPLETE)
    for k in (10, 11, 12):
        pairing.offer_current(k, f"sig{k}")
    assert pairing.pop_ready() == [] and not pairing.synced  # no batch yet to resume from
    pairing.offer_previous(11, "inbox11")
    assert _ran(pairing, pairing.pop_ready()) == [(12, "sig12", "inbox11", True)]
    pairing.offer_current(13, "sig13")
    pairing.offer_previous(12, "inbox12")
    assert _ran(pairing, pairing.pop_ready()) == [(13, "sig13", "inbox12", False)]


def test_evaluator_after_a_lost_step_signal_resumes_at_the_next_complete_step():
    pairing = StepPairing(Resync.FIRST_COMPLETE)
    pairing.offer_current(0, "sig0")
    for k in range(1, 4):
        pairing.offer_previous(k - 1, f"inbox{k - 1}")
        pairing.offer_current(k, f"sig{k}")
    assert [p.step_index for p in pairing.pop_ready()] == [0, 1, 2, 3]
    pairing.offer_previous(3, "inbox3")
    assert pairing.pop_ready() == []  # step signal 4 may still come
    pairing.offer_previous(4, "inbox4")
    pairing.offer_current(5, "sig5")  # signal 4 skipped: lost
    assert _ran(pairing, pairing.pop_ready()) == [(5, "sig5", "inbox4", True)]
    assert pairing.resyncs == 1


def test_evaluator_never_gives_up_step_zero():
    pairing = StepPairing(Resync.FIRST_COMPLETE)
    pairing.offer_previous(0, "inbox0")
    assert pairing.pop_ready() == []
    pairing.offer_current(0, "sig0")
    pairing.offer_current(1, "sig1")
    assert _ran(pairing, pairing.pop_ready()) == [(0, "sig0", None, False), (1, "sig1", "inbox0", False)]


def test_step_timer_resends_after_1_s_doubling_to_8_s_and_closes_the_step_at_its_deadline():
    timer = StepTimer(deadline_s=30.0)
    assert timer.poll(100.0) == (False, False)  # no step in flight
    timer.started(0.0)
    resends = [t for t in (x * 0.01 for x in range(0, 3001)) if timer.poll(t).resend]
    # First after > 1 s, then > 2, 4, 8, 8 s after the one before (each poll 10 ms apart).
    gaps = [round(b - a, 2) for a, b in zip([0.0] + resends, resends)]
    assert gaps == [1.01, 2.01, 4.01, 8.01, 8.01]
    assert not timer.poll(30.0).deadline_passed
    assert timer.poll(30.01).deadline_passed
    timer.started(40.0)  # the next step: the interval starts at 1 s again
    assert timer.resend_interval_s == 1.0
    assert not timer.poll(41.0).resend and timer.poll(41.01).resend
    timer.stopped()
    assert timer.poll(1000.0) == (False, False)


@pytest.mark.parametrize("kwargs, field", [({"deadline_s": 0.0}, "deadline_s"),
                                           ({"deadline_s": 1.0, "resend_initial_s": 0.0}, "resend_initial_s"),
                                           ({"deadline_s": 1.0, "resend_initial_s": 9.0}, "resend_max_s")])
def test_step_timer_refuses_bad_settings_naming_them(kwargs, field):
    with pytest.raises(ValueError, match=field):
        StepTimer(**kwargs)
