"""``robolab report``: an HTML page of plots of a recorded run, from its bag alone.

- :mod:`~robolab_ros.report.series` -- reading the bag (rosbags) and every plotted series,
  pure functions (no drawing), testable on their own;
- :mod:`~robolab_ros.report.figures` -- one matplotlib figure per series (Agg);
- :mod:`~robolab_ros.report.html` -- the sections, the summary table, ``index.html``;
- :mod:`~robolab_ros.report.cli` -- ``main(argv) -> int`` behind ``robolab report``.

No rclpy: a report is made from the bag files only, on any machine.
"""
