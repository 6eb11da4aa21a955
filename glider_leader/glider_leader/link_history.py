"""Delivery history of the comms channel and the communication indicator C_comm,i (Eq. 47).

The paper names a "communication quality indicator" C_comm,i but does not define
it. This module defines it from what the comms channel actually did (see
docs/leader.md, "Communication indicator"):

    ratio_i(k)   = delivered_i / attempted_i            over the steps (k - W, k]
    recency_i(k) = exp(-(k - k_last,i) / tau)           k_last,i: the newest step at which
                                                        a message of i was delivered
    C_comm,i(k)  = ratio_i(k) * recency_i(k)            in [0, 1]

with W = window_steps and tau = recency_time_steps. A sender with no attempt in
the window has ratio 0, and a sender never delivered has recency 0.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["LinkHistory"]


def _as_link_matrix(name: str, value: np.ndarray, n: int) -> np.ndarray:
    array = np.asarray(value)
    if array.shape != (n, n):
        raise ValueError(f"LinkHistory.record_step: {name} has shape {array.shape}, expected ({n}, {n}) "
                         "[sender, receiver]")
    if array.dtype != bool:
        # 0/1 integer masks are accepted; anything else is almost certainly a mix-up of arguments.
        if not (np.issubdtype(array.dtype, np.integer) and np.isin(array, (0, 1)).all()):
            raise ValueError(f"LinkHistory.record_step: {name} must be a bool (or 0/1) array, got dtype {array.dtype}")
        array = array.astype(bool)
    return array


class LinkHistory:
    """Delivery history of the comms channel, per sender.

    Memory is bounded: a ring buffer of ``window_steps`` slots, each holding, per
    sender, how many messages it attempted and how many were delivered at that
    step (receivers are summed out at record time, so a slot is (N,) not (N, N)).
    :meth:`record_step` is O(N^2); :meth:`quality` is O(window_steps * N).

    Parameters
    ----------
    n_gliders : int
        N, >= 1.
    window_steps : int
        W, >= 1: the delivery ratio at step k counts the steps (k - W, k].
    recency_time_steps : float
        tau (steps), > 0: the time constant of the recency factor.
    """

    def __init__(self, n_gliders: int, window_steps: int, recency_time_steps: float) -> None:
        for name, value in (("n_gliders", n_gliders), ("window_steps", window_steps)):
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise ValueError(f"LinkHistory.{name} = {value!r}: allowed an integer >= 1")
        if (isinstance(recency_time_steps, bool) or not isinstance(recency_time_steps, numbers.Real)
                or not math.isfinite(recency_time_steps) or recency_time_steps <= 0.0):
            raise ValueError(f"LinkHistory.recency_time_steps = {recency_time_steps!r}: allowed a finite number > 0")
        self._n = int(n_gliders)
        self._window = int(window_steps)
        self._tau = float(recency_time_steps)
        self._attempts = np.zeros((self._window, self._n), dtype=np.int64)
        self._deliveries = np.zeros((self._window, self._n), dtype=np.int64)
        # The step each slot holds (-1: empty). A slot is only counted when its step lies in the window,
        # so steps that were never recorded (gaps) simply contribute nothing.
        self._slot_step = np.full(self._window, -1, dtype=np.int64)
        self._last_delivered = np.full(self._n, -1, dtype=np.int64)
        self._last_step: int | None = None
        self._off_diagonal = ~np.eye(self._n, dtype=bool)

    @property
    def n_gliders(self) -> int:
        """N."""
        return self._n

    @property
    def window_steps(self) -> int:
        """W (steps)."""
        return self._window

    @property
    def recency_time_steps(self) -> float:
        """tau (steps)."""
        return self._tau

    @property
    def last_step(self) -> int | None:
        """The newest recorded step (None before the first)."""
        return self._last_step

    def record_step(self, step_index: int, attempted: np.ndarray, delivered: np.ndarray) -> None:
        """Record what the channel did at one step.

        Parameters
        ----------
        step_index : int
            k, >= 0, strictly greater than the previously recorded step (gaps allowed).
        attempted : numpy.ndarray
            (N, N) bool, [sender, receiver]: a message was sent (offered to the channel).
        delivered : numpy.ndarray
            (N, N) bool, [sender, receiver]: that message arrived. Must imply ``attempted``.
            The diagonal of both is ignored (a glider does not message itself).

        Raises
        ------
        ValueError
            Wrong shape or dtype, a step not after the last one, or a delivery without an attempt.
        """
        k = self._check_step("record_step", step_index)
        if self._last_step is not None and k <= self._last_step:
            raise ValueError(f"LinkHistory.record_step: step_index {k} is not after the last recorded step "
                             f"{self._last_step}")
        sent = _as_link_matrix("attempted", attempted, self._n) & self._off_diagonal
        arrived = _as_link_matrix("delivered", delivered, self._n) & self._off_diagonal
        orphan = arrived & ~sent
        if orphan.any():
            sender, receiver = (int(v) for v in np.argwhere(orphan)[0])
            raise ValueError(f"LinkHistory.record_step: delivered[{sender}, {receiver}] is True at step {k} "
                             "but attempted is False")
        # Slot k % W can only hold a step <= k - W (steps increase), which is outside the new window.
        slot = k % self._window
        self._attempts[slot] = sent.sum(axis=1)
        self._deliveries[slot] = arrived.sum(axis=1)
        self._slot_step[slot] = k
        self._last_delivered[arrived.any(axis=1)] = k
        self._last_step = k

    def delivery_ratio(self, step_index: int) -> np.ndarray:
        """Delivered / attempted messages of each sender over the steps (k - W, k].

        Returns
        -------
        numpy.ndarray
            (N,), dimensionless in [0, 1]; 0 for a sender with no attempt in the window.
        """
        k = self._check_query("delivery_ratio", step_index)
        in_window = (self._slot_step > k - self._window) & (self._slot_step >= 0)
        attempts = self._attempts[in_window].sum(axis=0)
        deliveries = self._deliveries[in_window].sum(axis=0)
        return np.where(attempts > 0, deliveries / np.maximum(attempts, 1), 0.0)

    def recency(self, step_index: int) -> np.ndarray:
        """exp(-(k - k_last,i) / tau) per sender; 0 for a sender never delivered.

        Returns
        -------
        numpy.ndarray
            (N,), dimensionless in [0, 1].
        """
        k = self._check_query("recency", step_index)
        heard = self._last_delivered >= 0
        since = np.where(heard, k - self._last_delivered, 0)
        return np.where(heard, np.exp(-since / self._tau), 0.0)

    def quality(self, step_index: int) -> np.ndarray:
        """C_comm,i = delivery ratio over the window x recency factor.

        Parameters
        ----------
        step_index : int
            k, not before the last recorded step (the history cannot be queried in the past).

        Returns
        -------
        numpy.ndarray
            (N,), dimensionless in [0, 1]; all 0 before anything was recorded.
        """
        return self.delivery_ratio(step_index) * self.recency(step_index)

    def _check_step(self, where: str, step_index: int) -> int:
        if isinstance(step_index, bool) or not isinstance(step_index, numbers.Integral) or step_index < 0:
            raise ValueError(f"LinkHistory.{where}: step_index = {step_index!r}, allowed an integer >= 0")
        return int(step_index)

    def _check_query(self, where: str, step_index: int) -> int:
        k = self._check_step(where, step_index)
        if self._last_step is not None and k < self._last_step:
            raise ValueError(f"LinkHistory.{where}: step_index {k} is before the last recorded step "
                             f"{self._last_step}; the history only answers for the present")
        return k
