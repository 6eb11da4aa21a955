"""One mission: the in-process engine, the comms channel and its node, run records, the launcher
of the distributed system and the mission command lines (core: no rclpy outside ``*_node.py``).

``engine`` (scenario, ocean, plant, controllers, comms and leader in one loop, with the ROS
system's step semantics), ``channel`` (the comms channel router; ``comms_node`` runs it over
DDS), ``record`` (the run record and its digest), ``mission_launcher`` (run_mission.sh),
``run_inprocess`` (run_inprocess.sh), ``run_node`` (run_node.sh). See docs/mission.md, docs/ros.md.
"""
