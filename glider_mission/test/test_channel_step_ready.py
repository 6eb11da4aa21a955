"""step_ready (core): when the comms channel routes a step, case by case (hand-made oracle)."""

import numpy as np

from glider_mission.channel import step_ready

T, F = True, False


def ready(**overrides) -> bool:
    # Everything of a 3-glider step in, rotation on, the evaluator alive, acknowledged with
    # evaluation 4, which is held.
    args = dict(have_state=np.array([T, T, T]), have_trajectory=np.array([T, T, T]),
                have_report=np.array([T, T, T]), alive=np.array([T, T, T]), rotation=True,
                leader_alive=True, leader_ack_index=4, announcements_held={3, 4}, closed=False)
    args.update(overrides)
    return step_ready(**args)


def test_everything_in_is_ready():
    assert ready()


def test_a_missing_state_is_never_ready_even_when_closed():
    assert not ready(have_state=np.array([T, F, T]))
    assert not ready(have_state=np.array([T, F, T]), closed=True)


def test_a_missing_prediction_waits_unless_its_controller_is_down_or_the_step_closed():
    missing = dict(have_trajectory=np.array([T, T, F]))
    assert not ready(**missing)
    assert ready(**missing, alive=np.array([T, T, F]))
    assert ready(**missing, closed=True)
    assert not ready(**missing, alive=np.array([F, T, T]))  # another glider is the dead one


def test_reports_count_only_with_rotation():
    missing = dict(have_report=np.array([F, T, T]))
    assert not ready(**missing)
    assert ready(**missing, alive=np.array([F, T, T]), have_trajectory=np.array([F, T, T]))
    assert ready(**missing, rotation=False)


def test_the_evaluators_acknowledgement_and_its_announcement_are_waited_for():
    assert not ready(leader_ack_index=None)
    assert not ready(leader_ack_index=None, rotation=False)
    assert not ready(leader_ack_index=5)  # evaluation 5 made, its announcement not here yet
    assert ready(leader_ack_index=5, rotation=False)
    assert ready(leader_ack_index=-1, announcements_held=set())  # no evaluation yet


def test_a_dead_evaluator_is_not_waited_for_but_reports_still_are():
    assert ready(leader_alive=False, leader_ack_index=None)
    assert not ready(leader_alive=False, leader_ack_index=None, have_report=np.array([T, F, T]))
    # Without rotation the evaluator's liveliness is not consulted: its acknowledgement is.
    assert not ready(leader_alive=False, leader_ack_index=None, rotation=False)
