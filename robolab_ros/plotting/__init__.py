"""Plots of the core's results (L2-L3, L8, L9): data first, drawing second.

Every plot is two functions: a pure ``*_data`` function that computes what is drawn from the
core (:mod:`robolab_ros.control.lti`, :mod:`robolab_ros.trajectories`,
:mod:`robolab_ros.vehicle.bicycle`) and returns it as a frozen dataclass, and a ``plot_*``
function that draws that data on a matplotlib ``Figure`` and returns it. Marked values are
artists with a ``gid`` (``'rise_time'``, ``'phase_margin'``, ...), so a test can read back what
a figure shows.

- :mod:`~robolab_ros.plotting.control` -- step response, Bode, Nyquist, pole-zero map.
- :mod:`~robolab_ros.plotting.trajectories` -- position, velocity, acceleration, jerk with
  the limits.
- :mod:`~robolab_ros.plotting.vehicle` -- yaw-rate gain against speed with V_char / V_crit.
- :mod:`~robolab_ros.plotting.cli` -- ``robolab plot step|bode|nyquist|pzmap|profile|yaw-rate``.

matplotlib is imported inside the drawing functions only (Agg canvas, no pyplot state), so
importing this package costs nothing and needs no display. No rclpy, no pybullet.
"""
