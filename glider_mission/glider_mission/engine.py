"""The in-process mission engine: scenario, ocean, plant, N controllers, comms and leader in one loop.

Step semantics (the distributed system of issue 6 uses exactly these; docs/mission.md):

At step k, time t_k = start + k dt:

1. The simulator derives every glider's navigation fix from the true state s_k
   (``glider_plant.navigation``).
2. The leader evaluator (a node of its own, ashore or on a support vessel, reached by
   satellite: the leader-election node of the ROS system) runs on the gliders'
   reports delivered so far, i.e. sent at steps <= k - 1, and the link history up to
   k - 1.
3. Every controller steps on its own fix, the leader it believes in (the newest
   announcement delivered to it), and the newest predictions delivered to it (sent at
   steps <= k - 1: non-cooperative DMPC, no dependence on message order).
4. The commands of step k are applied over [t_k, t_{k+1}): s_{k+1} = plant(s_k, u_k).
5. The comms channel handles the messages of step k (each glider's prediction to every
   other glider; each glider's report to the evaluator; the newest leader
   announcement from the evaluator to every glider) with the positions of s_k. Delivered
   messages are visible from step k + 1; every message yields an event.

Nothing a controller receives comes from the true state except through its own fix
(``test_mission_information``). Deterministic for a scenario and seed: the only random
draws are the comms model's, keyed by (seed, step, kind, sender, receiver).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from glider_dmpc.controller import OutgoingLeader, OwnFix, SharedTrajectory, make_controller
from glider_dmpc.modes import Mode
from glider_dmpc.scenario_controller import config_from_scenario, plan_from_scenario
from glider_leader.election import GliderReport, LeaderConfig, LeaderElection, LinkHistory
from glider_plant.dynamics import PlantCommand
from glider_plant.navigation import navigation_fixes
from glider_plant.scenario_plant import initial_fleet_state, plant_from_scenario
from ocean_env.comms import CommsModel, CommsParameters, MessageKind
from ocean_env.silent_zones import in_any_zone

CONTROLLER_TYPES = {"dmpc": "enhanced_dmpc", "mpc": "conventional_mpc", "adrc": "adrc"}


@dataclass(frozen=True)
class Announcement:
    """The newest leader announcement as a glider knows it.

    Attributes
    ----------
    evaluation_index : int
    leader_index, previous_leader : int
        0-based.
    switch_start_step : int
        k0 of Eq. (48); -1 when the announcement is not a switch.
    alpha : float
        Per-step decay of the outgoing leader's authority.
    """

    evaluation_index: int
    leader_index: int
    previous_leader: int
    switch_start_step: int
    alpha: float

    def outgoing_weight(self, step_index: int) -> float:
        """alpha^(k - k0) for a switch, else 0."""
        if self.switch_start_step < 0 or self.previous_leader == self.leader_index:
            return 0.0
        return float(self.alpha ** max(0, step_index - self.switch_start_step))


@dataclass
class StepLog:
    """Column buffers of the run record, filled step by step (see ``glider_mission.record``)."""

    n_steps: int
    n_gliders: int
    horizon_points: int
    arrays: dict = field(default_factory=dict)
    comms: list = field(default_factory=list)
    evaluations: list = field(default_factory=list)

    def __post_init__(self) -> None:
        t, n = self.n_steps, self.n_gliders
        state_fields = ("x_m", "y_m", "depth_m", "heading_rad", "speed_mps", "pitch_rad", "trim_ml", "engine_ml",
                        "energy_j")
        for name in state_fields:
            self.arrays["state/" + name] = np.zeros((t + 1, n))
        self.arrays["state/t_s"] = np.zeros(t + 1)
        self.arrays["state/phase"] = np.zeros((t + 1, n), dtype=np.int8)
        self.arrays["state/current_mps"] = np.zeros((t + 1, n, 3))
        self.arrays["state/in_silent_zone"] = np.zeros((t + 1, n), dtype=bool)
        for name in ("pitch_cmd_rad", "buoyancy_cmd_ml", "heading_cmd_rad", "crab_angle_rad", "rui",
                     "weight_scale_eta", "transition_fraction", "solve_time_s"):
            self.arrays["control/" + name] = np.zeros((t, n))
        for name, dtype in (("mode", np.int8), ("transition_from_mode", np.int8), ("solver_status", np.int8),
                            ("solver_iterations", np.int32), ("reference_age_steps", np.int32),
                            ("believed_leader", np.int16), ("active", bool), ("reachable", bool),
                            ("pitch_clamped", bool), ("trim_clamped", bool)):
            self.arrays["control/" + name] = np.zeros((t, n), dtype=dtype)
        self.arrays["control/current_estimate_mps"] = np.zeros((t, n, 2))
        self.arrays["control/predicted_positions_m"] = np.zeros((t, n, self.horizon_points, 2), dtype=np.float32)
        self.arrays["leader/leader_index"] = np.zeros(t, dtype=np.int16)
        self.arrays["leader/evaluated"] = np.zeros(t, dtype=bool)


@dataclass(frozen=True)
class MissionResult:
    """What ``run_mission`` returns.

    Attributes
    ----------
    arrays : dict of str to ndarray
        The run record's columns (names and units in ``glider_mission.record.FIELDS``).
    evaluations : list
        Every leader evaluation (``glider_leader.election.Evaluation``), in order.
    comms_events : ndarray
        Structured array of every message's fate (``glider_mission.record.COMMS_DTYPE``).
    controller : str
    seed : int
    scenario_mapping : dict
        The scenario as run (seed and controller type included).
    wall_s : float
        Wall-clock time of the loop (s); a diagnostic, not part of the record's digest.
    """

    arrays: dict
    evaluations: list
    comms_events: np.ndarray
    controller: str
    seed: int
    scenario_mapping: dict
    wall_s: float


def scenario_for_run(scenario, controller: str | None = None, seed: int | None = None):
    """The scenario with the controller type and seed of a run replaced (validated again)."""
    from ocean_env.scenario import scenario_from_mapping

    mapping = scenario.to_mapping()
    if controller is not None:
        if controller not in CONTROLLER_TYPES:
            raise ValueError(f"controller = {controller!r}: allowed {', '.join(CONTROLLER_TYPES)}")
        mapping["controller"]["type"] = CONTROLLER_TYPES[controller]
    if seed is not None:
        mapping["seed"] = int(seed)
    return scenario_from_mapping(mapping)


def run_mission(scenario, steps: int | None = None, progress: Callable[[int, int], None] | None = None,
                config_overrides: dict | None = None) -> MissionResult:
    """Fly the whole mission of ``scenario`` in one process.

    Parameters
    ----------
    scenario : ocean_env.scenario.Scenario
        Controller type and seed as given by the scenario (``scenario_for_run`` to change them).
    steps : int, optional
        Number of steps (default: the mission's, duration / dt).
    progress : callable(done, total), optional
        Called every step (cheap callers only).
    config_overrides : dict, optional
        ``dataclasses.replace`` fields for every glider's ControllerConfig (ablations, tuning).

    Returns
    -------
    MissionResult
    """
    n_steps = scenario.mission.step_count() if steps is None else int(steps)
    if n_steps < 1:
        raise ValueError(f"steps = {steps!r}: must be >= 1")
    n = scenario.formation.glider_count
    dt = float(scenario.mission.dt_s)
    plant = plant_from_scenario(scenario)
    state = initial_fleet_state(plant, scenario)
    base_config = config_from_scenario(scenario)
    if config_overrides:
        base_config = dataclasses.replace(base_config, **config_overrides)
    controllers = [make_controller(plan_from_scenario(scenario, i), base_config) for i in range(n)]
    horizon_points = controllers[0].horizon + 1
    zones = tuple(scenario.silent_zones())
    leader_cfg = LeaderConfig.from_scenario(scenario)
    rotation = bool(base_config.features.leader_rotation)
    initial_leader = int(scenario.formation.leader_index)
    election = LeaderElection(leader_cfg, n, initial_leader)
    links = LinkHistory(n, window_steps=max(1, int(round(leader_cfg.comm_window_s / dt))),
                        recency_time_steps=leader_cfg.comm_recency_time_s / dt)
    capacity_j = plant.params.battery_capacity_j
    battery0 = float(scenario.glider.initial_battery_fraction)

    log = StepLog(n_steps, n, horizon_points)
    a = log.arrays
    inbox: list[list[SharedTrajectory | None]] = [[None] * n for _ in range(n)]  # [receiver][sender]
    # Every glider starts knowing the initial leader (a-priori mission data).
    announced = [Announcement(-1, initial_leader, initial_leader, -1, leader_cfg.alpha) for _ in range(n)]
    latest_announcement = announced[0]
    comms_params = CommsParameters.from_scenario(scenario)
    evaluator_comms = CommsModel(dataclasses.replace(comms_params, range_limit_m=1e15), n + 1)
    evaluator_position = _outside_every_zone(scenario)
    alive_nodes = np.ones(n + 1, dtype=bool)
    to_evaluator = np.zeros((n + 1, n + 1), dtype=bool)
    to_evaluator[:n, n] = True
    from_evaluator = np.zeros((n + 1, n + 1), dtype=bool)
    from_evaluator[n, :n] = True
    alive = np.ones(n, dtype=bool)
    off_diagonal = ~np.eye(n, dtype=bool)
    leader_now = initial_leader
    comms_rows: list[tuple] = []
    glider_comms = CommsModel(comms_params, n)

    def record_state(k: int, st) -> None:
        a["state/t_s"][k] = st.t_s
        for name in ("x_m", "y_m", "depth_m", "heading_rad", "speed_mps", "pitch_rad", "trim_ml", "engine_ml",
                     "energy_j"):
            a["state/" + name][k] = getattr(st, name)
        a["state/phase"][k] = st.phase
        a["state/current_mps"][k] = st.current_mps
        a["state/in_silent_zone"][k] = in_any_zone(zones, st.x_m, st.y_m) if zones else False

    # At launch the deploying vessel knows every glider's position and charge: the evaluator
    # starts with those reports (step 0) instead of "never heard".
    fixes0 = navigation_fixes(state, 0, capacity_j, battery0)
    reports = [GliderReport(i, 0, float(fixes0.x_m[i]), float(fixes0.y_m[i]), float(fixes0.battery_fraction[i]))
               for i in range(n)]
    # Each report says whether its sender is in, or about to enter, a silent zone (the glider
    # knows the zones a priori): the evaluator then expects its silence instead of calling it lost.
    report_silent = np.zeros(n, dtype=bool)

    start_wall = time.perf_counter()
    record_state(0, state)
    for k in range(n_steps):
        fixes = navigation_fixes(state, k, capacity_j, battery0)
        # 2. Leader evaluation on what was delivered up to step k - 1.
        if rotation:
            lstep = election.step(k, float(fixes.t_s), list(reports), links.quality(k), report_silent.copy())
            if lstep.evaluation is not None:
                ev = lstep.evaluation
                log.evaluations.append(ev)
                a["leader/evaluated"][k] = True
                latest_announcement = Announcement(ev.evaluation_index, ev.leader, ev.previous_leader,
                                                   k if ev.switched else -1, leader_cfg.alpha)
            leader_now = lstep.leader_index
        a["leader/leader_index"][k] = leader_now

        # 3. Controllers.
        pitch_cmd = np.empty(n)
        trim_cmd = np.empty(n)
        heading_cmd = np.empty(n)
        active = np.empty(n, dtype=bool)
        predictions = []
        for i, ctrl in enumerate(controllers):
            fix = OwnFix(fixes.t_s, k, float(fixes.x_m[i]), float(fixes.y_m[i]), float(fixes.heading_rad[i]),
                         float(fixes.speed_mps[i]), float(fixes.pitch_rad[i]), float(fixes.trim_ml[i]))
            ann = announced[i]
            believed = ann.leader_index
            weight = ann.outgoing_weight(k)
            outgoing = None
            if weight > 0.0:
                outgoing = OutgoingLeader(ann.previous_leader, inbox[i][ann.previous_leader], weight)
            out = ctrl.step(fix, believed, inbox[i][believed], outgoing)
            cmd = out.command
            pitch_cmd[i], trim_cmd[i], heading_cmd[i] = cmd.pitch_cmd_rad, cmd.buoyancy_cmd_ml, cmd.heading_cmd_rad
            active[i] = out.mode != Mode.DORMANT
            predictions.append(out.predicted_positions_m)
            a["control/crab_angle_rad"][k, i] = cmd.crab_angle_rad
            a["control/rui"][k, i] = out.rui
            a["control/weight_scale_eta"][k, i] = out.weight_scale_eta
            a["control/transition_fraction"][k, i] = out.transition_fraction
            a["control/solve_time_s"][k, i] = out.solve_time_s
            a["control/mode"][k, i] = int(out.mode)
            a["control/transition_from_mode"][k, i] = int(out.transition_from_mode)
            a["control/solver_status"][k, i] = int(out.solver_status)
            a["control/solver_iterations"][k, i] = out.solver_iterations
            a["control/reference_age_steps"][k, i] = out.reference_age_steps
            a["control/believed_leader"][k, i] = believed
            a["control/reachable"][k, i] = out.reachable
            a["control/current_estimate_mps"][k, i] = out.current_estimate_mps
            a["control/predicted_positions_m"][k, i] = out.predicted_positions_m
        # The glider's own prediction of where it is one step ahead: inside a zone means its
        # report of this step is its last before the silence.
        if zones:
            ahead = np.stack([fixes.x_m, fixes.y_m], axis=1) + dt * a["control/current_estimate_mps"][k] + dt * (
                fixes.speed_mps[:, None] * np.stack([np.cos(fixes.heading_rad), np.sin(fixes.heading_rad)], axis=1))
            entering_zone = (np.asarray(in_any_zone(zones, fixes.x_m, fixes.y_m), dtype=bool)
                             | np.asarray(in_any_zone(zones, ahead[:, 0], ahead[:, 1]), dtype=bool))
        else:
            entering_zone = np.zeros(n, dtype=bool)
        a["control/pitch_cmd_rad"][k] = pitch_cmd
        a["control/buoyancy_cmd_ml"][k] = trim_cmd
        a["control/heading_cmd_rad"][k] = heading_cmd
        a["control/active"][k] = active

        # 4. Plant over [t_k, t_k+1).
        result = plant.step(state, PlantCommand(pitch_cmd_rad=pitch_cmd, trim_cmd_ml=trim_cmd,
                                                heading_cmd_rad=heading_cmd, active=active), dt)
        a["control/pitch_clamped"][k] = result.diagnostics.pitch_clamped
        a["control/trim_clamped"][k] = result.diagnostics.trim_clamped
        true_positions = np.stack([state.x_m, state.y_m], axis=1)
        state = result.state
        record_state(k + 1, state)

        # 5. Comms for the messages of step k (physics of s_k), visible from step k + 1.
        traj = glider_comms.deliver(k, MessageKind.TRAJECTORY, true_positions, alive, off_diagonal)
        links.record_step(k, traj.attempted, traj.delivered)
        senders, receivers = np.nonzero(traj.delivered)
        for i, j in zip(senders.tolist(), receivers.tolist()):
            inbox[j][i] = SharedTrajectory(glider_index=i, step_index=k, positions_m=predictions[i], dt_s=dt)
        comms_rows.extend(_event_rows(traj))
        if rotation:
            # The evaluator (node index n, ashore or on a support vessel, reached by satellite:
            # no range limit) hears each glider's report and sends the newest announcement to
            # every glider every step (the latched topic, relayed), each message through the
            # channel model like any other.
            node_positions = np.vstack([true_positions, evaluator_position])
            rep = evaluator_comms.deliver(k, MessageKind.REPORT, node_positions, alive_nodes, to_evaluator)
            for i in np.flatnonzero(rep.delivered[:n, n]).tolist():
                reports[i] = GliderReport(i, k, float(fixes.x_m[i]), float(fixes.y_m[i]),
                                          float(fixes.battery_fraction[i]))
                report_silent[i] = entering_zone[i]
            comms_rows.extend(_event_rows(rep))
            ann_d = evaluator_comms.deliver(k, MessageKind.LEADER_ANNOUNCEMENT, node_positions, alive_nodes,
                                            from_evaluator)
            for j in np.flatnonzero(ann_d.delivered[n, :n]).tolist():
                if latest_announcement.evaluation_index >= announced[j].evaluation_index:
                    announced[j] = latest_announcement
            comms_rows.extend(_event_rows(ann_d))
        if progress is not None:
            progress(k + 1, n_steps)
    wall = time.perf_counter() - start_wall

    from glider_mission.record import COMMS_DTYPE

    events = np.array(comms_rows, dtype=COMMS_DTYPE)
    return MissionResult(arrays=a, evaluations=log.evaluations, comms_events=events,
                         controller=base_config.name, seed=int(scenario.seed), scenario_mapping=scenario.to_mapping(),
                         wall_s=wall)


def _outside_every_zone(scenario) -> np.ndarray:
    """A position for the evaluator node that no silent zone contains (it is ashore), shape (2,) (m)."""
    d = scenario.domain
    return np.array([d.x_max_m + 1.0e6, d.y_max_m + 1.0e6])


def _event_rows(deliveries) -> list[tuple]:
    """(step, kind, source, destination, delivered, reason, distance) for every attempted message."""
    src, dst = np.nonzero(deliveries.attempted)
    if src.size == 0:
        return []
    delivered = deliveries.delivered[src, dst]
    reason = deliveries.reason[src, dst]
    distance = deliveries.distance_m[src, dst]
    step, kind = int(deliveries.step_index), int(deliveries.kind)
    return [(step, kind, int(s), int(d), bool(ok), int(r), float(m))
            for s, d, ok, r, m in zip(src.tolist(), dst.tolist(), delivered.tolist(), reason.tolist(),
                                      distance.tolist())]


class ProgressBar:
    """A text progress bar on a stream (stderr by default), redrawn at most every 0.5 % of the run."""

    def __init__(self, label: str, stream=None, width: int = 30) -> None:
        self.label, self.stream, self.width = label, stream if stream is not None else sys.stderr, width
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        permille = int(200 * done / max(1, total))
        if permille == self._last and done != total:
            return
        self._last = permille
        filled = int(self.width * done / max(1, total))
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] "
                          f"{100.0 * done / max(1, total):5.1f} % ({done}/{total} steps)")
        if done == total:
            self.stream.write("\n")
        self.stream.flush()


def mode_names() -> dict[int, str]:
    """Mode code -> name (the record stores codes)."""
    return {int(m): m.name for m in Mode}


def finite_or_none(value: float) -> float | None:
    """JSON-safe number: None for NaN or infinity."""
    return float(value) if value is not None and math.isfinite(value) else None
