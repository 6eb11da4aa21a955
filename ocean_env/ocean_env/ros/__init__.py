"""ROS-layer helpers shared by every node of the project: QoS profiles and topic names.

They live in the base Python package (every other package depends on ``ocean_env``) so
that one module defines each stream's QoS; no core module imports them
(tests/test_layering.py).
"""
