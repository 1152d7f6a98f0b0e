"""Closed-loop evaluation: one robot on a timed reference, the paper's references Eqs. 14-18, reference CSV files and the ``track`` command (pure, no ROS)."""
