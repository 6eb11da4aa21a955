"""The ROS layer of glider_bag that is not a node: command-line tools on rclpy (docs/tools.md).

docs/architecture.md: a module is in the ROS layer when its file is named ``*_node.py`` or
it lies in a subpackage named ``ros``; tests/test_layering.py checks that no core module
imports rclpy or a ROS-layer module. This subpackage holds what talks to DDS through rclpy
without being one of the mission's nodes:

- ``topic_tool``: ``bringup_scripts/topic.sh list|info|echo|hz``, topic inspection for the
  pip-only install, where the ``ros2`` CLI is not available (its output follows
  ``ros2 topic``'s).
- ``replay``: ``bringup_scripts/replay.sh BAG``, republishes a bag (raw CDR bytes, the
  recorded QoS) with ``/clock``, like ``ros2 bag play --clock``.

Nothing here is imported by the core modules or by the nodes; the core it uses (the bag
reader) never imports this.
"""
