"""The graph's vocabulary, shared by every node package and by no core.

- :mod:`cnc_ros.contract`: topic names, QoS, stamps (sample index k <-> time),
  the run id in ``frame_id``, timing modes, the lockstep window, exit codes.
- :mod:`cnc_ros.cdr`: the pre-encoded CDR messages of the per-sample topics.
- :mod:`cnc_ros.main`: a node's ``main``: context, executor, spin loop, signals.
- :mod:`cnc_ros.params`: ROS parameter helpers (declare, read, whole numbers).
- :mod:`cnc_ros.parent_watch`: ending a node whose parent (the runner) died.
- :mod:`cnc_ros.run_end`: ending the interpolator and the drives with the run's summary.

The cores (``cnc_interp`` apart from ``cnc_interp.node``, ``cnc_axis_drive``
apart from ``axis_drive_node``, ``cnc_analysis`` apart from ``nodes``) never
import this package: they run without rclpy.
"""
