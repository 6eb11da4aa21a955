"""GliderAgent: the newest prediction per sender, the newest announcement, Eq. (48)'s weight."""

from __future__ import annotations

import numpy as np
import pytest

from glider_dmpc.agent import Announcement, GliderAgent
from glider_dmpc.controller import MissionPlan, SharedTrajectory, enhanced_dmpc_config


def agent():
    plan = MissionPlan(track_origin_m=(0.0, 0.0), track_heading_rad=0.0,
                       slot_offsets_m=np.array([[0.0, 0.0], [-400.0, 400.0]]), own_index=1)
    return GliderAgent(plan, enhanced_dmpc_config(), initial_leader=0, alpha=0.2231)


def traj(step):
    return SharedTrajectory(0, step, np.full((21, 2), float(step)), 10.0)


def test_inbox_keeps_the_newest_prediction_even_when_an_old_one_arrives_late():
    a = agent()
    a.receive_trajectory(traj(5))
    a.receive_trajectory(traj(3))
    assert a._inbox[0].step_index == 5
    with pytest.raises(ValueError, match="glider_index"):
        a.receive_trajectory(SharedTrajectory(7, 1, np.zeros((2, 2)), 10.0))


def test_announcements_newer_or_equal_replace_older_ones_and_weights_decay():
    a = agent()
    assert a.announcement.evaluation_index == -1 and a.announcement.leader_index == 0
    a.receive_announcement(Announcement(3, 1, 0, 100, 0.2231))
    a.receive_announcement(Announcement(2, 0, 0, -1, 0.2231))  # older: ignored
    ann = a.announcement
    assert ann.leader_index == 1
    assert ann.outgoing_weight(100) == 1.0
    assert ann.outgoing_weight(102) == pytest.approx(0.2231 ** 2)
    assert Announcement(4, 1, 1, -1, 0.2231).outgoing_weight(50) == 0.0
    with pytest.raises(ValueError, match="alpha"):
        Announcement(0, 0, 0, -1, 1.5)
