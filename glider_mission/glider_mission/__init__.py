"""Mission engine, run records and metrics (core: no rclpy outside ``*_node.py`` and ``ros/``)."""
