"""ROS-side tools: rosbag2-compatible MCAP bag recorder, player, comparer and plotter.

``bagfmt`` is pure (mcap / rosbags / PyYAML / ament_index_python, no rclpy); the executables
``bag_record``, ``bag_play``, ``bag_compare`` and ``bag_plot`` are thin CLIs on top of it.
"""
