"""LinkHistory: the communication indicator C_comm,i on hand-made delivery patterns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glider_leader.link_history import LinkHistory

N = 3
ALL = ~np.eye(N, dtype=bool)  # every glider sends to both others


def links(*pairs):
    m = np.zeros((N, N), dtype=bool)
    for s, r in pairs:
        m[s, r] = True
    return m


def senders(*who):
    m = np.zeros((N, N), dtype=bool)
    for s in who:
        m[s] = True
    return m


@pytest.fixture
def history():
    """W = 4 steps, tau = 2 steps, and this pattern (each sender offers 2 messages a step when it sends):

    step 0: all send;        delivered 0->1, 1->0, 1->2          sender 0: 1/2, 1: 2/2, 2: 0/2
    step 1: all send;        delivered 0->1, 0->2, 2->0          sender 0: 2/2, 1: 0/2, 2: 1/2
    step 2: 0 and 1 send;    delivered 0->2, 1->0                sender 0: 1/2, 1: 1/2, 2: 0/0
    step 3: 0 and 1 send (and a self-message of 2, ignored); nothing delivered   0: 0/2, 1: 0/2, 2: 0/0
    """
    h = LinkHistory(N, window_steps=4, recency_time_steps=2.0)
    h.record_step(0, ALL, links((0, 1), (1, 0), (1, 2)))
    h.record_step(1, ALL, links((0, 1), (0, 2), (2, 0)))
    h.record_step(2, senders(0, 1), links((0, 2), (1, 0)))
    self_message = senders(0, 1)
    self_message[2, 2] = True
    h.record_step(3, self_message, self_message & np.eye(N, dtype=bool))
    return h


def test_quality_over_the_full_window(history):
    # Window (-1, 3] = steps 0..3.
    # sender 0: (1+2+1+0)/8 = 0.5,   last delivery step 2 -> exp(-(3-2)/2) = exp(-0.5) = 0.60653 -> 0.30327
    # sender 1: (2+0+1+0)/8 = 0.375, last delivery step 2 -> exp(-0.5)                          -> 0.22745
    # sender 2: (0+1)/4 = 0.25 (no attempts at 2, 3; its self-message ignored),
    #           last delivery step 1 -> exp(-1) = 0.36788                                       -> 0.09197
    np.testing.assert_allclose(history.delivery_ratio(3), [0.5, 0.375, 0.25])
    np.testing.assert_allclose(history.recency(3), [0.60653066, 0.60653066, 0.36787944], rtol=1e-7)
    np.testing.assert_allclose(history.quality(3), [0.30326533, 0.22744900, 0.09196986], rtol=1e-7)


def test_window_slides_and_old_steps_drop_out(history):
    # step 4: only 0 sends; 0->1 delivered. Window (0, 4] = steps 1..4 (step 0 drops out).
    history.record_step(4, senders(0), links((0, 1)))
    # sender 0: (2+1+0+1)/8 = 0.5, delivered at 4 -> recency 1                  -> 0.5
    # sender 1: (0+1+0)/(2+2+2) = 1/6, last delivery 2 -> exp(-1) = 0.36788     -> 0.061313
    # sender 2: 1/2 (step 1 only), last delivery 1 -> exp(-1.5) = 0.22313       -> 0.111565
    np.testing.assert_allclose(history.delivery_ratio(4), [0.5, 1.0 / 6.0, 0.5])
    np.testing.assert_allclose(history.quality(4), [0.5, 0.06131324, 0.11156508], rtol=1e-6)


def test_gap_in_the_record_and_query_ahead(history):
    # Nothing recorded for steps 4..9: at step 9 the window (5, 9] is empty, so every ratio is 0
    # (a sender with no attempt in the window gets 0, not the benefit of the doubt).
    np.testing.assert_array_equal(history.quality(9), [0.0, 0.0, 0.0])
    # Recording resumes after the gap: only step 10 in (6, 10].
    history.record_step(10, ALL, links((2, 0), (2, 1)))
    np.testing.assert_allclose(history.delivery_ratio(10), [0.0, 0.0, 1.0])
    # recency of 0 and 1: last delivery step 2 -> exp(-8/2) = exp(-4).
    np.testing.assert_allclose(history.recency(10), [math.exp(-4.0), math.exp(-4.0), 1.0])
    np.testing.assert_allclose(history.quality(10), [0.0, 0.0, 1.0])


def test_empty_history_and_never_delivered():
    h = LinkHistory(2, window_steps=10, recency_time_steps=5.0)
    np.testing.assert_array_equal(h.quality(0), [0.0, 0.0])
    both = np.array([[False, True], [True, False]])
    h.record_step(0, both, np.array([[False, True], [False, False]]))
    # sender 1 attempted but was never delivered: ratio 0 and recency 0.
    np.testing.assert_array_equal(h.quality(0), [1.0, 0.0])


def test_perfect_channel_gives_one():
    h = LinkHistory(5, window_steps=360, recency_time_steps=60.0)
    full = ~np.eye(5, dtype=bool)
    for k in range(1000):
        h.record_step(k, full, full)
    np.testing.assert_array_equal(h.quality(999), np.ones(5))


def test_memory_is_bounded_by_the_window():
    h = LinkHistory(4, window_steps=7, recency_time_steps=3.0)
    full = ~np.eye(4, dtype=bool)
    for k in range(500):
        h.record_step(k, full, full if k % 2 else np.zeros((4, 4), dtype=bool))
    arrays = [v for v in vars(h).values() if isinstance(v, np.ndarray)]
    assert sum(a.size for a in arrays) <= 3 * 7 * 4 + 4 * 4 + 4
    # Window (492, 499]: steps 493..499, deliveries at the odd ones 493, 495, 497, 499 -> 4/7.
    np.testing.assert_allclose(h.delivery_ratio(499), np.full(4, 4.0 / 7.0))


def test_integer_masks_are_accepted():
    h = LinkHistory(2, window_steps=2, recency_time_steps=1.0)
    h.record_step(0, np.array([[0, 1], [1, 0]]), np.array([[0, 1], [0, 0]]))
    np.testing.assert_array_equal(h.delivery_ratio(0), [1.0, 0.0])


def test_refusals():
    with pytest.raises(ValueError, match="window_steps"):
        LinkHistory(3, window_steps=0, recency_time_steps=1.0)
    with pytest.raises(ValueError, match="n_gliders"):
        LinkHistory(0, window_steps=3, recency_time_steps=1.0)
    with pytest.raises(ValueError, match="recency_time_steps"):
        LinkHistory(3, window_steps=3, recency_time_steps=0.0)
    h = LinkHistory(N, window_steps=4, recency_time_steps=2.0)
    with pytest.raises(ValueError, match="shape"):
        h.record_step(0, np.ones((2, 2), dtype=bool), np.ones((2, 2), dtype=bool))
    with pytest.raises(ValueError, match="dtype"):
        h.record_step(0, np.full((N, N), 0.5), np.zeros((N, N)))
    with pytest.raises(ValueError, match=r"delivered\[0, 1\].*attempted is False"):
        h.record_step(0, links((1, 0)), links((0, 1)))
    h.record_step(5, ALL, ALL)
    with pytest.raises(ValueError, match="not after"):
        h.record_step(5, ALL, ALL)
    with pytest.raises(ValueError, match="before the last recorded step"):
        h.quality(4)
