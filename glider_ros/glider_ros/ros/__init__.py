"""ROS-layer helpers shared by every node of the project: QoS profiles, topic names, parameters,
simulated time and the node lifecycle.

One module defines each stream's QoS (``qos``); no core module imports anything here
(tests/test_layering.py).
"""
