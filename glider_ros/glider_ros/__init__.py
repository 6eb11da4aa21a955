"""The ROS layer that every node of the project shares (docs/architecture.md, docs/ros.md).

Core (no rclpy; tested without ROS): ``lockstep`` (how a node pairs a step's own message with
the comms channel's batch, and the simulator's re-send and deadline timer), ``run_environment``
(the run-wide environment variables: liveliness lease, fault stop step), ``shm_cleanup``
(Fast DDS shared-memory segments left by killed processes).

ROS layer (``ros/``, on rclpy): ``qos`` (every stream's QoS profile, in one module), ``topics``
(topic names), ``params`` (parameter declaration helpers), ``sim_time`` (stamps from ``/clock``),
``lifecycle`` (start-up, liveliness events, spinning, shutdown of the nodes).
"""
