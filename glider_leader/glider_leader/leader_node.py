"""The leader-election node: the fleet's leader evaluator (``glider_leader.evaluator``) over ROS.

Lockstep (docs/ros.md): at ``/simulation/step`` k, once the comms channel's evaluator
inbox of step k - 1 has arrived (reports and the trajectory exchange's fate), it runs
the evaluation of step k; an evaluation is published on ``/leader/announcement``
(latched: transient local, keep last 1) with its whole score table; then it
acknowledges step k on ``/simulation/ack`` with the index of the newest announcement,
so that the channel relays exactly that one.

Without leader rotation (the baselines) it evaluates nothing and only acknowledges.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType

from glider_leader.election import GliderReport, LeaderConfig
from glider_leader.evaluator import Evaluator, ReportMessage, launch_reports
from glider_msgs.msg import EvaluatorInbox, LeaderAnnouncement, LeaderCandidateScore, LockstepSignal
from glider_ros.lockstep import Resync, StepPairing
from glider_ros.ros import qos, topics
from glider_ros.ros.lifecycle import LockstepNode, run_nodes
from glider_ros.ros.params import check_unknown_parameters
from glider_ros.ros.sim_time import stamp_of
from ocean_env.scenario import ScenarioError, load_scenario


@dataclass(frozen=True)
class LeaderNodeParameters:
    """Read once: the scenario as run, and the frame name."""

    scenario_path: str
    frame_id: str


def announcement_message(ev, config: LeaderConfig, t_s: float, frame_id: str) -> LeaderAnnouncement:
    """LeaderAnnouncement of an Evaluation, field by field (ids are index + 1)."""
    msg = LeaderAnnouncement()
    msg.header.stamp, msg.header.frame_id = stamp_of(t_s), frame_id
    msg.step_index, msg.evaluation_index, msg.trigger = int(ev.step_index), int(ev.evaluation_index), int(ev.trigger)
    msg.leader_id, msg.previous_leader_id = int(ev.leader) + 1, int(ev.previous_leader) + 1
    msg.switched, msg.no_eligible_candidate = bool(ev.switched), bool(ev.no_eligible_candidate)
    msg.switch_start_time = stamp_of(t_s)
    msg.authority_decay_rate_per_s = float(config.switch_rate_per_s)
    msg.weight_energy, msg.weight_position, msg.weight_comm = config.w_energy, config.w_position, config.w_comm
    msg.energy_threshold, msg.position_match_threshold = config.energy_threshold, config.position_threshold
    msg.position_tolerance_m = config.sigma_p_m
    center = np.asarray(ev.formation_center_m, dtype=float)
    msg.formation_center.x = float(center[0]) if np.isfinite(center[0]) else 0.0
    msg.formation_center.y = float(center[1]) if np.isfinite(center[1]) else 0.0
    rows = []
    for c in ev.candidates:
        row = LeaderCandidateScore()
        row.glider_id = int(c.glider_index) + 1
        for name in ("energy_fraction", "distance_to_center_m", "position_match", "comm_quality", "energy_normalized",
                     "position_normalized", "comm_normalized", "score"):
            value = float(getattr(c, name))
            setattr(row, name, value if np.isfinite(value) else 0.0)
        for name in ("energy_eligible", "position_eligible", "reachable", "eligible"):
            setattr(row, name, bool(getattr(c, name)))
        rows.append(row)
    msg.candidates = rows
    return msg


class LeaderNode(LockstepNode):
    """See the module docstring."""

    def __init__(self) -> None:
        super().__init__("leader")
        self.declare_parameter("scenario_path", "", ParameterDescriptor(
            description="scenario YAML as run (seed, controller type)", read_only=True))
        self.declare_parameter("frame_id", "mission", ParameterDescriptor(
            description="mission frame name stamped on messages", read_only=True))
        self.params = LeaderNodeParameters(scenario_path=str(self.get_parameter("scenario_path").value),
                                           frame_id=str(self.get_parameter("frame_id").value))
        check_unknown_parameters(self)
        scenario = load_scenario(self.params.scenario_path)
        from glider_dmpc.scenario_controller import config_from_scenario

        self.rotation = bool(config_from_scenario(scenario).features.leader_rotation)
        self.n = scenario.formation.glider_count
        self.dt_s = float(scenario.mission.dt_s)
        self.start_time_s = float(scenario.mission.start_time_s)
        self.config = LeaderConfig.from_scenario(scenario)
        self.evaluator = Evaluator(self.config, self.n, int(scenario.formation.leader_index), launch_reports(scenario))
        self.incarnation = int.from_bytes(os.urandom(6), "big")
        self.latest_evaluation_index = -1
        self._pairing: StepPairing[LockstepSignal, EvaluatorInbox] = StepPairing(Resync.FIRST_COMPLETE)
        self.announcement_pub = self.create_publisher(LeaderAnnouncement, topics.LEADER_ANNOUNCEMENT,
                                                      qos.LATCHED_LIVELY)
        self.ack_pub = self.create_publisher(LockstepSignal, topics.ACK, qos.CONTROL)
        self.create_subscription(LockstepSignal, topics.STEP, self._on_step, qos.CONTROL_LIVELY,
                                 event_callbacks=self.watch_simulator(LockstepSignal))
        self.create_subscription(EvaluatorInbox, topics.EVALUATOR_INBOX, self._on_inbox, qos.CONTROL)
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_progress = self._wall.now()
        self.create_timer(5.0, self._report_stall, clock=self._wall)

    def _report_stall(self) -> None:
        """Say what step k still waits for when nothing moved for 5 s (diagnostic, wall clock)."""
        if (self._wall.now() - self._last_progress).nanoseconds < 5e9:
            return
        k = self._pairing.next_step
        no_step, no_inbox = self._pairing.waiting_for()
        missing = ([f"step signal {k}"] if no_step else []) + ([f"evaluator inbox {k - 1}"] if no_inbox else [])
        steps, inboxes = self._pairing.held()
        steps_text = f"{steps[0]}..{steps[-1]}" if steps else "none"
        inboxes_text = f"{inboxes[0]}..{inboxes[-1]}" if inboxes else "none"
        self.get_logger().warning(f"step {k} waits for: {', '.join(missing) or 'nothing (?)'}; held step signals "
                                  f"{steps_text}, inboxes {inboxes_text}; synced {self._pairing.synced}")

    def _on_step(self, msg: LockstepSignal) -> None:
        if msg.source == LockstepSignal.SOURCE_SIMULATOR:
            self._pairing.offer_current(int(msg.step_index), msg)
        self._try_step()

    def _on_inbox(self, msg: EvaluatorInbox) -> None:
        self._pairing.offer_previous(int(msg.step_index), msg)
        self._try_step()

    def _resume(self, k0: int, inbox: EvaluatorInbox) -> None:
        """After a restart mid-mission (docs/ros.md, "Dead nodes, restarts"): the pairing
        (glider_ros.lockstep, rule FIRST_COMPLETE) starts at the first step whose inbox k0 - 1 is
        held; resume from the announcement that inbox says the fleet holds."""
        relayed = list(inbox.relayed_announcements)
        # Never resume backwards: after a resync this incarnation may already have evaluated
        # beyond what the inbox says the fleet holds (seen: evaluation index 2 issued twice).
        if self.rotation and relayed and int(relayed[-1].evaluation_index) > self.latest_evaluation_index:
            ann = relayed[-1]
            self.evaluator.resume(int(ann.leader_id) - 1, int(ann.evaluation_index), int(ann.step_index))
            self.latest_evaluation_index = int(ann.evaluation_index)
            self.get_logger().info(f"restarted at step {k0}: the fleet follows glider {ann.leader_id} (evaluation "
                                   f"{ann.evaluation_index} of step {ann.step_index}); continuing after it")
        else:
            self.get_logger().info(f"restarted at step {k0}")

    def _try_step(self) -> None:
        for ready in self._pairing.pop_ready():
            k = ready.step_index
            if ready.previous is not None:
                if ready.resynced:
                    self._resume(k, ready.previous)
                self._apply_inbox(ready.previous)
            t_s = self.start_time_s + k * self.dt_s
            last = self.evaluator.last_step
            if self.rotation and (last is None or k > last):
                step = self.evaluator.step(k, t_s)
                if step.evaluation is not None:
                    self.announcement_pub.publish(announcement_message(step.evaluation, self.config, t_s,
                                                                       self.params.frame_id))
                    self.latest_evaluation_index = int(step.evaluation.evaluation_index)
            ack = LockstepSignal(step_index=k, source=LockstepSignal.SOURCE_LEADER, incarnation=self.incarnation,
                                 latest_evaluation_index=self.latest_evaluation_index)
            ack.header.stamp, ack.header.frame_id = stamp_of(t_s), self.params.frame_id
            self.ack_pub.publish(ack)
            self._last_progress = self._wall.now()

    def _apply_inbox(self, msg: EvaluatorInbox) -> None:
        n = int(msg.glider_count)
        attempted = np.array(msg.trajectory_attempted, dtype=bool).reshape(n, n)
        delivered = np.array(msg.trajectory_delivered, dtype=bool).reshape(n, n)
        self.evaluator.record_links(int(msg.step_index), attempted, delivered)
        for r in msg.reports:
            self.evaluator.receive_report(ReportMessage(
                GliderReport(int(r.glider_id) - 1, int(r.step_index), float(r.x_m), float(r.y_m),
                             float(r.battery_fraction)), bool(r.entering_silent_zone)))


def main(argv: list[str] | None = None) -> int:
    return run_nodes("leader_node", lambda: [LeaderNode()], argv, errors=(ScenarioError, ValueError),
                     stop_when_exit_status=True)


if __name__ == "__main__":
    sys.exit(main())
