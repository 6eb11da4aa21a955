"""Multi-objective leader evaluation and rotation of the formation (Section 4.3 of Lu et al., 2026) and the leader-election node.

Core library (no ROS): ``glider_leader.election`` scores every glider (screening,
position match, normalised energy / position / communication indicators, Eqs. 44-47),
decides on triggers (initial, silent-zone exit, periodic, leader lost, manual) with
hysteresis (switch margin, minimum tenure), and supplies the exponential authority
hand-over of Eq. 48; ``glider_leader.link_history`` turns the comms channel's
deliveries into the communication indicator. Every formula and choice: docs/leader.md.
The leader-election node is not written yet.
"""
