"""The interpolator node (the only rclpy code of this package).

- :mod:`~cnc_interp.node.interpolator_node`: publishes one setpoint per sample.
- :mod:`~cnc_interp.node.realtime`: its timing logic kept free of rclpy
  (the catch-up schedule, the lateness report), tested on its own.
"""
