"""The controller of one glider as a ROS 2 node, in the glider's namespace (/glider_<id>).

It converts messages to the core's types, calls ``GliderAgent`` (the same object the
in-process engine drives) and publishes. Lockstep: step k runs when the navigation fix
of step k and the comms channel's delivery batch of step k - 1 have both arrived
(docs/ros.md); nothing depends on the order in which they arrive.

Run one glider per process:

    ros2 run glider_dmpc controller_node --ros-args -r __ns:=/glider_1 \
        -p glider_id:=1 -p mission_path:=run/controller_mission.yaml -p use_sim_time:=true

or several in one process (one node per glider, one executor; the composition
convention for large fleets): ``controller_node --glider-ids 1,2,3 --ros-args -p
mission_path:=...``. The node reads only the controller mission file (a-priori data),
never the scenario, which holds the true ocean.
"""

from __future__ import annotations

import array
import math
import os
import signal
import sys
from dataclasses import dataclass

import numpy as np
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor

from glider_dmpc.agent import Announcement, GliderAgent
from glider_dmpc.controller import OwnFix, SharedTrajectory
from glider_dmpc.mission_file import load_controller_mission
from glider_msgs.msg import (ControlCommand, GliderReport, InboxBatch, LockstepSignal, NavigationFix,
                             PredictedTrajectory)
from glider_ros.lockstep import Resync, StepPairing
from glider_ros.ros import qos, topics
from glider_ros.ros.lifecycle import LockstepNode, run_nodes
from glider_ros.ros.params import check_unknown_parameters
from glider_ros.run_environment import FAULT_STOP_ENV, fault_stop_step

CONTROLLER_CODES = {"enhanced_dmpc": ControlCommand.CONTROLLER_ENHANCED_DMPC,
                    "conventional_mpc": ControlCommand.CONTROLLER_CONVENTIONAL_MPC,
                    "adrc": ControlCommand.CONTROLLER_ADRC}


@dataclass(frozen=True)
class ControllerNodeParameters:
    """The node's parameters, read once.

    Attributes
    ----------
    glider_id : int
        1..N; must match the namespace /glider_<id>.
    mission_path : str
        The controller mission file (``glider_dmpc.mission_file``): a-priori data only.
    frame_id : str
        Mission frame name stamped on every message.
    """

    glider_id: int
    mission_path: str
    frame_id: str


def _descriptor(description: str, read_only: bool = True, integer_range=None) -> ParameterDescriptor:
    d = ParameterDescriptor(description=description, read_only=read_only)
    if integer_range is not None:
        d.integer_range = [IntegerRange(from_value=integer_range[0], to_value=integer_range[1], step=1)]
    return d


def shared_trajectory(msg: PredictedTrajectory) -> SharedTrajectory:
    positions = np.column_stack((np.asarray(msg.x_m, dtype=float), np.asarray(msg.y_m, dtype=float)))
    return SharedTrajectory(glider_index=int(msg.glider_id) - 1, step_index=int(msg.step_index),
                            positions_m=positions, dt_s=float(msg.dt_s))


def announcement(msg, dt_s: float) -> Announcement:
    """The core's Announcement from a LeaderAnnouncement."""
    alpha = math.exp(-msg.authority_decay_rate_per_s * dt_s)
    return Announcement(evaluation_index=int(msg.evaluation_index), leader_index=int(msg.leader_id) - 1,
                        previous_leader=int(msg.previous_leader_id) - 1 if msg.previous_leader_id else
                        int(msg.leader_id) - 1,
                        switch_start_step=int(msg.step_index) if msg.switched else -1, alpha=alpha)


class ControllerNode(LockstepNode):
    """One glider's controller (see the module docstring)."""

    def __init__(self, glider_id: int | None = None, namespace: str | None = None) -> None:
        kwargs = {"namespace": namespace} if namespace else {}
        super().__init__("controller", **kwargs)
        self.declare_parameter("glider_id", glider_id if glider_id is not None else 1,
                               _descriptor("this glider's id, 1..N (namespace /glider_<id>)",
                                           integer_range=(1, 65535)))
        self.declare_parameter("mission_path", "", _descriptor(
            "controller mission YAML (a-priori data only: track, slots, zones, timing, controller parameters)"))
        self.declare_parameter("frame_id", "mission", _descriptor("mission frame name stamped on messages"))
        self.params = ControllerNodeParameters(
            glider_id=int(self.get_parameter("glider_id").value),
            mission_path=str(self.get_parameter("mission_path").value),
            frame_id=str(self.get_parameter("frame_id").value))
        check_unknown_parameters(self)
        mission = load_controller_mission(self.params.mission_path)
        n = len(mission.plans)
        if not 1 <= self.params.glider_id <= n:
            raise ValueError(f"parameter glider_id = {self.params.glider_id}: allowed 1..{n} (the mission's gliders)")
        self.index = self.params.glider_id - 1
        self.dt_s = mission.dt_s
        self.start_time_s = mission.start_time_s
        self.agent = GliderAgent(mission.plans[self.index], mission.config, mission.initial_leader, mission.alpha)
        self.controller_code = CONTROLLER_CODES[mission.config.name]
        # A new incarnation at every start: the simulator rejects commands of an older one.
        self.incarnation = int.from_bytes(os.urandom(6), "big")
        self._pairing: StepPairing[NavigationFix, InboxBatch] = StepPairing(Resync.NEWEST_CURRENT)
        self.command_pub = self.create_publisher(ControlCommand, topics.CONTROL_COMMAND, qos.CONTROL_LIVELY)
        self.trajectory_pub = self.create_publisher(PredictedTrajectory, topics.PREDICTED_TRAJECTORY,
                                                    qos.CONTROL_LIVELY)
        self.report_pub = self.create_publisher(GliderReport, topics.REPORT, qos.CONTROL_LIVELY)
        self._stop_at_step = fault_stop_step(self.params.glider_id)
        self.rejected_trajectories = 0  # received predictions the core refused (NaN, a wrong id)
        # Asking for the simulator's lease makes Fast DDS watch it (with none asked, a killed
        # simulator was only noticed when its participant's 20 s lease ran out).
        self.create_subscription(NavigationFix, topics.NAVIGATION_FIX, self._on_fix, qos.CONTROL_LIVELY,
                                 event_callbacks=self.watch_simulator(LockstepSignal))
        self.create_subscription(InboxBatch, topics.INBOX, self._on_inbox, qos.CONTROL)

    # Callbacks store, then step.
    def _on_fix(self, msg: NavigationFix) -> None:
        self._pairing.offer_current(int(msg.step_index), msg)
        self._try_step()

    def _on_inbox(self, msg: InboxBatch) -> None:
        self._pairing.offer_previous(int(msg.step_index), msg)
        self._try_step()

    def _try_step(self) -> None:
        # The pairing (glider_ros.lockstep, rule NEWEST_CURRENT) decides which steps can run: at a
        # normal start from step 0; after a restart mid-mission from the oldest fix the
        # transient-local history replays (its commands for past steps are rejected by the
        # simulator as stale, and counted), and from the newest fix when the replayed histories
        # do not line up.
        for ready in self._pairing.pop_ready():
            if ready.previous is not None:
                self._apply_inbox(ready.step_index, ready.previous)
            self._step(ready.current)

    def _apply_inbox(self, k: int, batch: InboxBatch) -> None:
        for traj in batch.trajectories:
            try:
                self.agent.receive_trajectory(shared_trajectory(traj))
            except ValueError as err:
                # A forged or corrupt prediction (NaN, a wrong id) is refused by the core; it is
                # skipped like a lost one (the held prediction is used) and counted, never
                # allowed to stop the controller or reach a command.
                self.rejected_trajectories += 1
                self.get_logger().warning(
                    f"step {k}: prediction of glider {traj.glider_id} (step {traj.step_index}) refused: "
                    f"{err} ({self.rejected_trajectories} refused so far)",
                    throttle_duration_sec=10.0)
        for ann in batch.announcements:
            self.agent.receive_announcement(announcement(ann, self.dt_s))

    def _step(self, fix_msg: NavigationFix) -> None:
        k = int(fix_msg.step_index)
        if k == self._stop_at_step:
            self._stop_at_step = None
            self.get_logger().warning(f"step {k}: {FAULT_STOP_ENV}: stopping this process (SIGSTOP)")
            os.kill(os.getpid(), signal.SIGSTOP)
        # The step's time from its index, exactly as the in-process engine computes it.
        fix = OwnFix(self.start_time_s + k * self.dt_s, k, fix_msg.x_m, fix_msg.y_m,
                     fix_msg.heading_rad, fix_msg.speed_through_water_mps, abs(fix_msg.pitch_rad),
                     abs(fix_msg.net_buoyancy_ml))
        result = self.agent.step(fix)
        out = result.output
        header_stamp = fix_msg.header.stamp
        traj = PredictedTrajectory()
        traj.header.stamp = header_stamp
        traj.header.frame_id = self.params.frame_id
        traj.glider_id = self.params.glider_id
        traj.step_index = k
        traj.incarnation = self.incarnation
        traj.leader_id = result.believed_leader + 1
        traj.is_leader = result.believed_leader == self.index
        traj.dt_s = self.dt_s
        # array.array('d') is what rclpy stores a float64[] as: assigned without a per-element check.
        positions = np.ascontiguousarray(out.predicted_positions_m, dtype=float)
        traj.x_m = array.array("d", positions[:, 0].tobytes())
        traj.y_m = array.array("d", positions[:, 1].tobytes())
        report = GliderReport()
        report.header.stamp = header_stamp
        report.header.frame_id = self.params.frame_id
        report.glider_id = self.params.glider_id
        report.step_index = k
        report.incarnation = self.incarnation
        report.x_m = fix_msg.x_m
        report.y_m = fix_msg.y_m
        report.battery_fraction = fix_msg.battery_fraction
        report.entering_silent_zone = bool(result.entering_silent_zone)
        cmd = ControlCommand()
        cmd.header.stamp = header_stamp
        cmd.header.frame_id = self.params.frame_id
        cmd.glider_id = self.params.glider_id
        cmd.step_index = k
        cmd.incarnation = self.incarnation
        cmd.controller = self.controller_code
        cmd.mode = int(out.mode)
        cmd.transition_from_mode = int(out.transition_from_mode)
        cmd.transition_fraction = float(out.transition_fraction)
        cmd.pitch_cmd_rad = out.command.pitch_cmd_rad
        cmd.buoyancy_cmd_ml = out.command.buoyancy_cmd_ml
        cmd.heading_cmd_rad = out.command.heading_cmd_rad
        cmd.crab_angle_rad = out.command.crab_angle_rad
        cmd.reachable = bool(out.reachable)
        cmd.rui = float(out.rui)
        cmd.weight_scale_eta = float(out.weight_scale_eta)
        cmd.current_estimate_mps.x = float(out.current_estimate_mps[0])
        cmd.current_estimate_mps.y = float(out.current_estimate_mps[1])
        cmd.solver_status = int(out.solver_status)
        cmd.solver_iterations = int(out.solver_iterations)
        cmd.solve_time_s = float(out.solve_time_s)
        # The channel's inputs first, the command last: the simulator waits for the commands and
        # the channel's acknowledgement, so the order only shortens the step.
        self.trajectory_pub.publish(traj)
        self.report_pub.publish(report)
        self.command_pub.publish(cmd)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv if argv is None else argv)
    glider_ids: list[int] = []
    if "--glider-ids" in args:
        i = args.index("--glider-ids")
        try:
            glider_ids = [int(x) for x in args[i + 1].split(",") if x]
        except (IndexError, ValueError):
            sys.stderr.write("controller_node: --glider-ids needs a comma-separated list of ids, e.g. 1,2,3\n")
            return 2
        del args[i:i + 2]
    if glider_ids:
        return run_nodes("controller_node",
                         lambda: [ControllerNode(glider_id=g, namespace=f"/glider_{g}") for g in glider_ids], args,
                         stop_when_exit_status=True)
    return run_nodes("controller_node", lambda: [ControllerNode()], args, stop_when_exit_status=True)


if __name__ == "__main__":
    sys.exit(main())
