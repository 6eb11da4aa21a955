"""Routing of one step's messages through the comms model: who offers what to whom.

``ChannelRouter.route(k, positions)`` decides, for the messages of step k, the fate of
every prediction (glider to glider), every report (glider to the evaluator) and every
copy of the newest announcement (evaluator to glider). The in-process engine and the
comms channel node call the same router, so their deliveries are the same.

The evaluator is node index N of a second, (N + 1)-node channel whose range limit is
lifted (satellite link) and whose position no silent zone contains (ashore).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ocean_env.comms import CommsModel, CommsParameters, MessageKind, StepDeliveries


@dataclass(frozen=True)
class StepRouting:
    """The fate of step k's messages.

    Attributes
    ----------
    trajectories : StepDeliveries
        (N, N) [sender, receiver].
    reports, announcements : StepDeliveries or None
        (N + 1, N + 1) with the evaluator at index N; None without leader rotation.
    """

    trajectories: StepDeliveries
    reports: StepDeliveries | None
    announcements: StepDeliveries | None

    def report_delivered(self, n: int) -> np.ndarray:
        """(N,) bool: glider i's report reached the evaluator."""
        return self.reports.delivered[:n, n] if self.reports is not None else np.zeros(n, dtype=bool)

    def announcement_delivered(self, n: int) -> np.ndarray:
        """(N,) bool: the announcement reached glider j."""
        return self.announcements.delivered[n, :n] if self.announcements is not None else np.zeros(n, dtype=bool)

    def event_rows(self) -> list[tuple]:
        """(step, kind, source, destination, delivered, reason, distance) for every message, in the
        order trajectories, reports, announcements, sender-major (the run record's comms/events)."""
        rows = []
        for d in (self.trajectories, self.reports, self.announcements):
            if d is not None:
                rows.extend(event_rows(d))
        return rows


def event_rows(deliveries: StepDeliveries) -> list[tuple]:
    """(step, kind, source, destination, delivered, reason, distance) for every attempted message."""
    src, dst = np.nonzero(deliveries.attempted)
    if src.size == 0:
        return []
    step, kind = int(deliveries.step_index), int(deliveries.kind)
    return [(step, kind, int(s), int(d), bool(ok), int(r), float(m))
            for s, d, ok, r, m in zip(src.tolist(), dst.tolist(), deliveries.delivered[src, dst].tolist(),
                                      deliveries.reason[src, dst].tolist(), deliveries.distance_m[src, dst].tolist())]


class ChannelRouter:
    """See the module docstring.

    Parameters
    ----------
    scenario : ocean_env.scenario.Scenario
    with_evaluator : bool
        Route reports and announcements (leader rotation on).
    """

    def __init__(self, scenario, with_evaluator: bool) -> None:
        n = scenario.formation.glider_count
        self.n = n
        self.with_evaluator = bool(with_evaluator)
        params = CommsParameters.from_scenario(scenario)
        self._gliders = CommsModel(params, n)
        self._evaluator = CommsModel(dataclasses.replace(params, range_limit_m=1e15), n + 1)
        d = scenario.domain
        self._evaluator_position = np.array([d.x_max_m + 1.0e6, d.y_max_m + 1.0e6])
        self._alive = np.ones(n, dtype=bool)
        self._alive_nodes = np.ones(n + 1, dtype=bool)
        self._off_diagonal = ~np.eye(n, dtype=bool)
        self._to_evaluator = np.zeros((n + 1, n + 1), dtype=bool)
        self._to_evaluator[:n, n] = True
        self._from_evaluator = np.zeros((n + 1, n + 1), dtype=bool)
        self._from_evaluator[n, :n] = True

    def route(self, step_index: int, positions_m: np.ndarray, alive: np.ndarray | None = None) -> StepRouting:
        """The fate of step ``step_index``'s messages.

        Parameters
        ----------
        positions_m : ndarray, shape (N, 2)
            True positions at step k (the physical channel depends on where the gliders are).
        alive : ndarray of bool, shape (N,), optional
            Gliders whose controller is up (default: all).
        """
        alive_g = self._alive if alive is None else np.asarray(alive, dtype=bool)
        traj = self._gliders.deliver(step_index, MessageKind.TRAJECTORY, positions_m, alive_g, self._off_diagonal)
        if not self.with_evaluator:
            return StepRouting(traj, None, None)
        nodes = np.vstack([positions_m, self._evaluator_position])
        alive_n = self._alive_nodes if alive is None else np.append(alive_g, True)
        reports = self._evaluator.deliver(step_index, MessageKind.REPORT, nodes, alive_n, self._to_evaluator)
        announcements = self._evaluator.deliver(step_index, MessageKind.LEADER_ANNOUNCEMENT, nodes, alive_n,
                                                self._from_evaluator)
        return StepRouting(traj, reports, announcements)


def step_ready(*, have_state: np.ndarray, have_trajectory: np.ndarray, have_report: np.ndarray,
               alive: np.ndarray, rotation: bool, leader_alive: bool, leader_ack_index: int | None,
               announcements_held, closed: bool = False) -> bool:
    """Whether the comms channel can route step k with what has arrived for it.

    Parameters
    ----------
    have_state, have_trajectory, have_report, alive : ndarray of bool, shape (N,)
        Per glider: its true state of step k arrived (from the simulator); its prediction and
        its report for the evaluator arrived; its controller is alive (liveliness). A
        controller that is not alive is not waited for: its messages are NODE_DOWN drops.
    rotation : bool
        Leader rotation on (then reports and the evaluator's acknowledgement count).
    leader_alive : bool
        The leader evaluator is alive. While it is not, nobody waits for it and the newest
        announcement held is relayed, so the gliders keep the last leader.
    leader_ack_index : int or None
        The evaluator's acknowledgement of step k: the newest evaluation index it had made
        (-1: none yet); None while no acknowledgement arrived.
    announcements_held : container of int
        Evaluation indices of the announcements the channel holds.
    closed : bool
        The simulator moved past step k (a state of step k + 1 arrived) before the channel's
        acknowledgement of k: it only does so when k's deadline passed, i.e. a controller was
        stalled (alive, but silent). What did not arrive for k by then would reach nobody in
        time, so k is routed with what is here (once every state is in); waiting instead would
        hold the whole fleet's inboxes for as long as one controller stalls.
    """
    if not bool(np.all(have_state)):
        return False
    if closed:
        return True
    alive = np.asarray(alive, dtype=bool)
    if bool(np.any(alive & ~np.asarray(have_trajectory, dtype=bool))):
        return False
    reports_in = not bool(np.any(alive & ~np.asarray(have_report, dtype=bool)))
    if rotation and not leader_alive:
        return reports_in
    if leader_ack_index is None:
        return False
    if rotation:
        if not reports_in:
            return False
        if leader_ack_index >= 0 and leader_ack_index not in announcements_held:
            return False
    return True
