"""The leader evaluator as a node of the fleet: what it has heard, and its evaluation per step.

``Evaluator`` holds the newest report delivered from each glider (with the glider's
"entering a silent zone" flag), the link history of the trajectory exchange, and the
election. The in-process engine and the leader-election node drive it through the
same calls (``receive_report``, ``record_links``, ``step``), so their choices agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from glider_leader.election import GliderReport, LeaderConfig, LeaderElection, LeaderStep
from glider_leader.link_history import LinkHistory


@dataclass(frozen=True)
class ReportMessage:
    """A glider's report as the channel delivers it to the evaluator.

    Attributes
    ----------
    report : GliderReport
        Own fix position and battery fraction at the step it was made.
    entering_silent_zone : bool
        The sender was in, or predicted itself one step from, a silent zone.
    """

    report: GliderReport
    entering_silent_zone: bool


def launch_reports(scenario) -> list[GliderReport]:
    """What the evaluator knows at launch: every glider's start position and initial charge."""
    starts = np.asarray(scenario.formation_start_positions_m(), dtype=float)
    battery0 = float(np.clip(scenario.glider.initial_battery_fraction, 0.0, 1.0))
    return [GliderReport(i, 0, float(starts[i, 0]), float(starts[i, 1]), battery0) for i in range(starts.shape[0])]


class Evaluator:
    """Leader evaluation on what the channel delivered.

    Parameters
    ----------
    config : LeaderConfig
    n_gliders : int
    initial_leader : int
    launch_reports : sequence of GliderReport, optional
        What the evaluator knows at launch (each glider's step-0 position and charge,
        known to the deploying vessel); without them every glider is "never heard" at
        step 0.
    """

    def __init__(self, config: LeaderConfig, n_gliders: int, initial_leader: int,
                 launch_reports: Sequence[GliderReport] | None = None) -> None:
        self.config = config
        self.n = int(n_gliders)
        self.election = LeaderElection(config, self.n, int(initial_leader))
        self.links = LinkHistory(self.n, window_steps=config.comm_window_steps,
                                 recency_time_steps=config.comm_recency_time_steps)
        self._reports: list[GliderReport | None] = [None] * self.n
        self._silent = np.zeros(self.n, dtype=bool)
        for report in launch_reports or ():
            self._reports[report.glider_index] = report

    @property
    def leader_index(self) -> int:
        return self.election.leader_index

    def resume(self, leader_index: int, last_evaluation_index: int, last_evaluation_step: int) -> None:
        """After a restart: continue from the newest announcement (``LeaderElection.resume``).

        The reports and link history start empty again and fill from the next deliveries.
        """
        self.election.resume(leader_index, last_evaluation_index, last_evaluation_step)

    @property
    def last_step(self) -> int | None:
        """The last step evaluated (or resumed at); None before the first."""
        return self.election.last_step

    def receive_report(self, message: ReportMessage) -> None:
        """Keep the newest report of each glider (a late older one is ignored)."""
        r = message.report
        held = self._reports[r.glider_index]
        if held is None or r.step_index >= held.step_index:
            self._reports[r.glider_index] = r
            self._silent[r.glider_index] = bool(message.entering_silent_zone)

    def record_links(self, step_index: int, attempted: np.ndarray, delivered: np.ndarray) -> None:
        """The trajectory exchange's fate at ``step_index`` ((N, N) bool, [sender, receiver])."""
        self.links.record_step(step_index, attempted, delivered)

    def step(self, step_index: int, t_s: float) -> LeaderStep:
        """Evaluate at step k on the reports and links delivered up to step k - 1."""
        return self.election.step(step_index, t_s, list(self._reports), self.links.quality(step_index),
                                  self._silent.copy())
