"""Workspace tools: MCAP recorder and player in the rosbag2 layout, scenario launcher, report, and a minimal ros2 command for environments without ros2cli."""
