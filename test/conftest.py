"""Test isolation: every test run gets its own ROS_DOMAIN_ID and localhost-only discovery.

Set before rclpy is imported anywhere, so DDS traffic never leaves this machine and concurrent
runs (developers, CI) do not see each other's nodes.
"""
import os

# Domain IDs 1..100 are safe for any participant count on Linux; derive one from the PID.
os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("MPLBACKEND", "Agg")
