"""The comms channel node: relays the gliders' and the evaluator's messages, or drops them.

For step k it collects what was sent (every glider's ``predicted_trajectory`` and
``report`` of step k, the evaluator's acknowledgement of step k with the newest
announcement), takes the true positions of step k from the simulator's ground truth
(``/glider_<id>/state``: the physical channel depends on where the gliders really
are), asks ``ChannelRouter`` (the same as the in-process engine's) what is delivered,
and publishes one ``inbox`` batch per glider, one ``/leader/evaluator_inbox``, a
``/comms/events`` message for every dropped message (with the reason; what was delivered
is in the inbox batches),
and finally its acknowledgement of step k on ``/simulation/ack``. Silent-zone
blackouts are thus dropped topics, each one recorded.
"""

from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks

from glider_mission.channel import ChannelRouter, step_ready
from glider_msgs.msg import (CommsEvent, EvaluatorInbox, GliderReport, GliderState, InboxBatch, LeaderAnnouncement,
                             LockstepSignal, PredictedTrajectory)
from ocean_env.comms import MessageKind
from glider_ros.ros import qos, topics
from glider_ros.ros.lifecycle import liveliness_transition, LockstepNode, run_nodes
from glider_ros.ros.params import check_unknown_parameters
from glider_ros.ros.sim_time import stamp_of
from ocean_env.scenario import ScenarioError, load_scenario

_KIND_TOPIC = {MessageKind.TRAJECTORY: topics.PREDICTED_TRAJECTORY, MessageKind.REPORT: topics.REPORT}


@dataclass(frozen=True)
class CommsNodeParameters:
    """Read once: the scenario as run, and the frame name."""

    scenario_path: str
    frame_id: str


class _Step:
    """What has arrived for one step."""

    def __init__(self, n: int) -> None:
        self.positions = np.full((n, 2), np.nan)
        self.have_state = np.zeros(n, dtype=bool)
        self.trajectories: list[PredictedTrajectory | None] = [None] * n
        self.reports: list[GliderReport | None] = [None] * n
        self.leader_ack: LockstepSignal | None = None


class CommsNode(LockstepNode):
    """See the module docstring."""

    def __init__(self) -> None:
        super().__init__("comms")
        self.declare_parameter("scenario_path", "", ParameterDescriptor(
            description="scenario YAML as run (seed, controller type)", read_only=True))
        self.declare_parameter("frame_id", "mission", ParameterDescriptor(
            description="mission frame name stamped on messages", read_only=True))
        self.params = CommsNodeParameters(scenario_path=str(self.get_parameter("scenario_path").value),
                                          frame_id=str(self.get_parameter("frame_id").value))
        check_unknown_parameters(self)
        scenario = load_scenario(self.params.scenario_path)
        from glider_dmpc.scenario_controller import config_from_scenario

        self.rotation = bool(config_from_scenario(scenario).features.leader_rotation)
        self.n = scenario.formation.glider_count
        self.dt_s = float(scenario.mission.dt_s)
        self.start_time_s = float(scenario.mission.start_time_s)
        self.router = ChannelRouter(scenario, with_evaluator=self.rotation)
        self.incarnation = int.from_bytes(os.urandom(6), "big")
        self._steps: dict[int, _Step] = {}
        self._announcements: dict[int, LeaderAnnouncement] = {}
        self._next_step = 0
        n = self.n
        self.inbox_pubs = [self.create_publisher(InboxBatch, topics.glider_topic(i, topics.INBOX), qos.CONTROL)
                           for i in range(n)]
        self.evaluator_pub = self.create_publisher(EvaluatorInbox, topics.EVALUATOR_INBOX, qos.CONTROL)
        self.events_pub = self.create_publisher(CommsEvent, topics.COMMS_EVENTS, qos.EVENTS)
        self.ack_pub = self.create_publisher(LockstepSignal, topics.ACK, qos.CONTROL)
        self._alive = np.ones(n, dtype=bool)
        watch = self.watch_simulator(LockstepSignal)
        for i in range(n):
            self.create_subscription(GliderState, topics.glider_topic(i, topics.STATE), self._on_state,
                                     qos.TRUTH_LIVELY, **({"event_callbacks": watch} if i == 0 else {}))
            self.create_subscription(
                PredictedTrajectory, topics.glider_topic(i, topics.PREDICTED_TRAJECTORY), self._on_trajectory,
                qos.CONTROL_LIVELY,
                event_callbacks=SubscriptionEventCallbacks(liveliness=functools.partial(self._on_liveliness, i),
                                                       use_default_callbacks=False))
            self.create_subscription(GliderReport, topics.glider_topic(i, topics.REPORT), self._on_report,
                                     qos.CONTROL_LIVELY)
        # The leader evaluator's liveliness (its announcements are lively): while it is gone the
        # channel does not wait for its acknowledgements and relays the newest announcement it
        # holds, so the gliders keep the last leader; a restarted evaluator is waited for again.
        self._leader_alive = True
        self.leader_liveliness_events: list[tuple[int, bool]] = []
        self.create_subscription(LeaderAnnouncement, topics.LEADER_ANNOUNCEMENT, self._on_announcement,
                                 qos.LATCHED_LIVELY,
                                 event_callbacks=SubscriptionEventCallbacks(liveliness=self._on_leader_liveliness,
                                                                            use_default_callbacks=False))
        self.create_subscription(LockstepSignal, topics.ACK, self._on_ack, qos.CONTROL)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_progress = self._wall.now()
        self.create_timer(5.0, self._report_stall, clock=self._wall)

    def _report_stall(self) -> None:
        """Say what step k still waits for when nothing moved for 5 s (diagnostic, wall clock)."""
        if (self._wall.now() - self._last_progress).nanoseconds < 5e9:
            return
        slot = self._steps.get(self._next_step)
        if slot is None:
            self.get_logger().info(f"waiting for anything of step {self._next_step}")
            return
        missing = [f"state of {i + 1}" for i in np.flatnonzero(~slot.have_state)]
        missing += [f"trajectory of {i + 1}" for i, t in enumerate(slot.trajectories) if t is None]
        if self.rotation:
            missing += [f"report of {i + 1}" for i, r in enumerate(slot.reports) if r is None]
        if slot.leader_ack is None:
            missing.append("leader acknowledgement")
        elif int(slot.leader_ack.latest_evaluation_index) >= 0 and \
                int(slot.leader_ack.latest_evaluation_index) not in self._announcements:
            missing.append(f"announcement {slot.leader_ack.latest_evaluation_index}")
        self.get_logger().warning(f"step {self._next_step} waits for: {', '.join(missing)}")

    def _slot(self, k: int) -> _Step | None:
        if k < self._next_step:
            return None  # a late duplicate of a finished step
        return self._steps.setdefault(k, _Step(self.n))

    # Callbacks store, then step.
    def _on_state(self, msg: GliderState) -> None:
        slot = self._slot(int(msg.step_index))
        if slot is not None and 1 <= msg.glider_id <= self.n:
            slot.positions[msg.glider_id - 1] = (msg.x_m, msg.y_m)
            slot.have_state[msg.glider_id - 1] = True
        self._try_route()

    def _on_trajectory(self, msg: PredictedTrajectory) -> None:
        slot = self._slot(int(msg.step_index))
        if slot is not None and 1 <= msg.glider_id <= self.n:
            slot.trajectories[msg.glider_id - 1] = msg
        self._try_route()

    def _on_report(self, msg: GliderReport) -> None:
        slot = self._slot(int(msg.step_index))
        if slot is not None and 1 <= msg.glider_id <= self.n:
            slot.reports[msg.glider_id - 1] = msg
        self._try_route()

    def _on_announcement(self, msg: LeaderAnnouncement) -> None:
        self._announcements[int(msg.evaluation_index)] = msg
        self._try_route()

    def _on_ack(self, msg: LockstepSignal) -> None:
        if msg.source == LockstepSignal.SOURCE_LEADER:
            slot = self._slot(int(msg.step_index))
            if slot is not None:
                slot.leader_ack = msg
            self._try_route()

    def _on_liveliness(self, i: int, status) -> None:
        alive = liveliness_transition(status)
        if alive is None:
            return
        if alive != bool(self._alive[i]):
            self._alive[i] = alive
            self.get_logger().info(f"controller of glider {i + 1} {'alive' if alive else 'not alive'}: "
                                   f"{'its messages are relayed again' if alive else 'dropped as NODE_DOWN'}")
            self._try_route()

    def _on_leader_liveliness(self, status) -> None:
        alive = liveliness_transition(status)
        if alive is None or alive == self._leader_alive or not self.rotation:
            return
        self._leader_alive = alive
        self.leader_liveliness_events.append((self._next_step, alive))
        if alive:
            self.get_logger().info(f"step {self._next_step}: the leader evaluator is alive again: its "
                                   "acknowledgements are awaited again")
        else:
            self.get_logger().warning(f"step {self._next_step}: the leader evaluator is not alive (liveliness "
                                      f"lease {qos.LIVELINESS_LEASE_S:g} s ran out): relaying the newest "
                                      "announcement, not waiting for it")
        self._try_route()

    def _newest_announcement(self) -> LeaderAnnouncement | None:
        return self._announcements[max(self._announcements)] if self._announcements else None

    def _closed(self, k: int) -> bool:
        """The simulator moved past step k (a state of step k + 1 arrived): see step_ready."""
        later = self._steps.get(k + 1)
        return later is not None and bool(later.have_state.any())

    def _ready(self, slot: _Step, closed: bool = False) -> bool:
        ack = slot.leader_ack
        return step_ready(have_state=slot.have_state,
                          have_trajectory=np.array([t is not None for t in slot.trajectories]),
                          have_report=np.array([r is not None for r in slot.reports]), alive=self._alive,
                          rotation=self.rotation, leader_alive=self._leader_alive,
                          leader_ack_index=None if ack is None else int(ack.latest_evaluation_index),
                          announcements_held=self._announcements, closed=closed)

    def _try_route(self) -> None:
        while self._next_step in self._steps and \
                self._ready(self._steps[self._next_step], self._closed(self._next_step)):
            if self.final_step is not None and self._next_step >= self.final_step:
                # s_T is published for the record, not stepped on: once the controllers leave at
                # the end nobody is waited for, and routing it would add an inbox after the mission.
                return
            k = self._next_step
            self._route(k, self._steps.pop(k))
            self._next_step = k + 1
            self._last_progress = self._wall.now()

    def _route(self, k: int, slot: _Step) -> None:
        n = self.n
        stamp = stamp_of(self.start_time_s + k * self.dt_s)
        # A glider counts as up for this step when it is alive and its prediction arrived.
        up = np.array([bool(a) and t is not None for a, t in zip(self._alive, slot.trajectories)])
        routing = self.router.route(k, slot.positions, None if up.all() else up)
        traj = routing.trajectories
        if slot.leader_ack is not None and self._leader_alive:
            latest = int(slot.leader_ack.latest_evaluation_index)
            # None for an announcement not here yet: only on a step closed by its deadline.
            announcement = self._announcements.get(latest) if latest >= 0 else None
        else:
            announcement = self._newest_announcement()
        ann_ok = routing.announcement_delivered(n)
        for j in range(n):
            batch = InboxBatch(step_index=k, destination_id=j + 1)
            batch.header.stamp, batch.header.frame_id = stamp, self.params.frame_id
            batch.trajectories = [slot.trajectories[i] for i in np.flatnonzero(traj.delivered[:, j]).tolist()]
            if announcement is not None and ann_ok[j]:
                batch.announcements = [announcement]
            self.inbox_pubs[j].publish(batch)
        inbox = EvaluatorInbox(step_index=k, glider_count=n)
        inbox.header.stamp, inbox.header.frame_id = stamp, self.params.frame_id
        inbox.reports = [slot.reports[i] for i in np.flatnonzero(routing.report_delivered(n)).tolist()
                         if slot.reports[i] is not None]
        inbox.trajectory_attempted = [bool(v) for v in traj.attempted.ravel()]
        inbox.trajectory_delivered = [bool(v) for v in traj.delivered.ravel()]
        newest = self._newest_announcement()
        if newest is not None:
            inbox.relayed_announcements = [newest]
        self.evaluator_pub.publish(inbox)
        for step, kind, src, dst, delivered, reason, distance in routing.event_rows():
            if delivered:
                # Deliveries are the inbox batches themselves; a drop is never silent. (One message
                # per delivery as well cost 30 publishes per step: most of the channel's time.)
                continue
            ev = CommsEvent(step_index=step, delivered=delivered, reason=reason, distance_m=distance,
                            message_step_index=step)
            ev.header.stamp, ev.header.frame_id = stamp, self.params.frame_id
            # Index N is the evaluator: id 0 (the leader-election node) in CommsEvent.
            ev.source_id = 0 if src == n else src + 1
            ev.destination_id = 0 if dst == n else dst + 1
            if kind == MessageKind.LEADER_ANNOUNCEMENT:
                ev.topic = topics.LEADER_ANNOUNCEMENT
            else:
                ev.topic = topics.glider_topic(src, _KIND_TOPIC[MessageKind(kind)])
            self.events_pub.publish(ev)
        ack = LockstepSignal(step_index=k, source=LockstepSignal.SOURCE_COMMS, incarnation=self.incarnation,
                             latest_evaluation_index=-1)
        ack.header.stamp, ack.header.frame_id = stamp, self.params.frame_id
        self.ack_pub.publish(ack)


def main(argv: list[str] | None = None) -> int:
    return run_nodes("comms_node", lambda: [CommsNode()], argv, errors=(ScenarioError, ValueError),
                     stop_when_exit_status=True)


if __name__ == "__main__":
    sys.exit(main())
