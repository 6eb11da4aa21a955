"""rosbag2 (Jazzy, MCAP storage) bags: writing, reading, repair, message definitions (core: no rclpy),
the recorder node and, in ``ros/``, the replay and topic tools.

- writer.BagWriter: one bag directory (``<name>_0.mcap`` + ``metadata.yaml``), chunked and
  fsync'ed chunk by chunk; what recorder_node writes with.
- schema.message_definition: the full ``ros2msg`` definition of a type, as rosbag2 stores it.
- reader.bag_info / reader.iter_messages: describe a bag (truncated or not), read its messages.
- repair.repair_bag: salvage a truncated or damaged bag into a new complete one (``bag.sh repair``).
- cli: ``bringup_scripts/bag.sh``.

See docs/bags.md.
"""

from glider_bag.reader import (BagDamagedError, BagInfo, BagMessage, BagNotFoundError, BagTruncatedError,
                               TopicInfo, bag_info, iter_messages)
from glider_bag.schema import SchemaNotFoundError, message_definition, type_description_hash
from glider_bag.writer import (BagError, BagExistsError, BagSummary, BagWriter, offered_qos_profiles_yaml,
                               qos_profile_dict)

__all__ = [
    "BagDamagedError", "BagError", "BagExistsError", "BagInfo", "BagMessage", "BagNotFoundError", "BagSummary",
    "BagTruncatedError", "BagWriter", "SchemaNotFoundError", "TopicInfo", "bag_info", "iter_messages",
    "message_definition", "offered_qos_profiles_yaml", "qos_profile_dict", "type_description_hash",
]
