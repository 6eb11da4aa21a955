"""DeliveryTracker (core, no ROS): gaps of one writer's numbering, duplicates of a sample."""

from glider_bag.delivery import DeliveryTracker


def test_gaps_of_a_single_writer_are_the_missing_numbers():
    t = DeliveryTracker()
    accepted = [t.accept(1_000 + n, n) for n in (1, 2, 5, 6, 10)]
    assert accepted == [True] * 5
    # Missing: 3, 4 and 7, 8, 9.
    assert (t.lost_gaps, t.duplicates, t.last_sequence) == (5, 0, 10)


def test_a_restarted_writer_counting_from_1_again_is_no_loss():
    t = DeliveryTracker()
    for n in (1, 2, 3):
        t.accept(100 + n, n)
    for n in (1, 2):
        t.accept(900 + n, n)
    assert (t.lost_gaps, t.duplicates, t.last_sequence) == (0, 0, 2)


def test_the_same_sample_twice_is_a_duplicate_and_not_a_gap():
    t = DeliveryTracker()
    assert t.accept(10, 1) and t.accept(20, 2)
    assert not t.accept(10, 1) and not t.accept(20, 2)
    assert t.accept(30, 3)
    assert (t.lost_gaps, t.duplicates, t.last_sequence) == (0, 2, 3)


def test_two_writers_same_number_different_stamps_are_both_kept_and_no_gaps_counted():
    t = DeliveryTracker()
    t.several_publishers()
    # Writer A numbers 1, 2, 3; writer B 1, 2 (other stamps): interleaved, nothing lost or doubled.
    for stamp, n in ((10, 1), (11, 1), (20, 2), (21, 2), (40, 3)):
        assert t.accept(stamp, n)
    assert (t.lost_gaps, t.duplicates) == (0, 0)


def test_unknown_info_is_always_accepted():
    t = DeliveryTracker()
    assert t.accept(None, None) and t.accept(None, None) and t.accept(0, 0) and t.accept(5, None)
    # A sequence number without a stamp: gaps still counted, no duplicate check possible.
    assert t.accept(None, 1) and t.accept(None, 1) and t.accept(None, 3)
    assert (t.lost_gaps, t.duplicates) == (1, 0)


def test_only_the_most_recent_keys_are_remembered():
    t = DeliveryTracker(recent_keys=3)
    for n in range(1, 6):
        t.accept(n * 10, n)
    assert not t.accept(50, 5) and not t.accept(30, 3)  # among the last 3
    assert t.accept(10, 1)  # forgotten: accepted again (bounded memory)
    assert t.duplicates == 2
