"""Workspace tools of birotor.

MCAP recorder and player in the rosbag2 layout, the scenario launcher, the report, and a
minimal ros2 command for environments without ros2cli.
"""
