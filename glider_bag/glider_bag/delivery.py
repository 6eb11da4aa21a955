"""What the recorder learns from each delivery's DDS message info: losses and duplicates.

Core module (no rclpy): the recorder node passes each taken message's source timestamp and
publication sequence number, and records the message only when ``DeliveryTracker.accept`` says so.

Two things are counted here:

- Gaps. One writer numbers its samples 1, 2, 3 ...; a keep-last reader that overwrote samples
  the recorder had not taken leaves a gap in those numbers, and the gap is the count of lost
  messages. Counted only while the topic has a single publisher: the message info does not say
  which writer a number belongs to.
- Duplicates. When the recorder re-subscribes a topic (a second publisher appeared, e.g. a
  restarted node whose dead predecessor is still listed), the new reader receives the writers'
  transient-local history while the old reader may already have delivered some of the same
  samples. A sample delivered twice carries the same source timestamp and sequence number both
  times; two different samples never do (one writer's numbers are unique, and two writers
  stamping the same nanosecond with the same number is not a case seen in practice). So a
  recently seen (source timestamp, sequence number) pair is a duplicate: dropped and counted.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

# Keys kept per topic for the duplicate check. A duplicate arrives within a re-subscription's
# history replay (at most the reader depth, 2000 by default, of samples), so this many of the
# most recent deliveries cover it with room to spare; memory about 1 MB per topic at most.
RECENT_KEYS = 8192


@dataclass
class DeliveryTracker:
    """Per-topic bookkeeping of the deliveries (sequence gaps, duplicates).

    Attributes
    ----------
    single_publisher : bool
        True while the topic has had one publisher only (gaps are counted only then).
    last_sequence : int or None
        The newest publication sequence number seen.
    lost_gaps : int
        Messages missing from the single writer's numbering (overwritten before taken).
    duplicates : int
        Deliveries dropped because the same sample had already been accepted.
    """

    single_publisher: bool = True
    last_sequence: int | None = None
    lost_gaps: int = 0
    duplicates: int = 0
    recent_keys: int = RECENT_KEYS
    _order: deque = field(default_factory=deque, repr=False)
    _seen: set = field(default_factory=set, repr=False)

    def several_publishers(self) -> None:
        """A second writer appeared: from now on the numbers interleave and gaps are not counted."""
        self.single_publisher = False

    def accept(self, source_timestamp_ns: int | None, sequence: int | None) -> bool:
        """Take note of one delivery; False when it is a duplicate of an accepted one.

        Parameters
        ----------
        source_timestamp_ns : int or None
            The writer's timestamp of the sample (ns), from the message info; None or <= 0 when
            unknown (the delivery is then always accepted and not checked for gaps).
        sequence : int or None
            The writer's publication sequence number (from 1); None or <= 0 when unknown.
        """
        if not isinstance(sequence, int) or sequence <= 0:
            return True
        if isinstance(source_timestamp_ns, int) and source_timestamp_ns > 0:
            key = (source_timestamp_ns, sequence)
            if key in self._seen:
                self.duplicates += 1
                return False
            self._seen.add(key)
            self._order.append(key)
            if len(self._order) > self.recent_keys:
                self._seen.discard(self._order.popleft())
        last = self.last_sequence
        if self.single_publisher and last is not None and sequence > last + 1:
            self.lost_gaps += sequence - last - 1
        if last is None or sequence > last or self.single_publisher:
            # Backwards with one publisher: a new writer (a restarted node) counting from 1 again.
            self.last_sequence = sequence
        return True
