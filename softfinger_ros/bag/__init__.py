"""rosbag2-compatible MCAP bag tooling built on ``mcap`` (no rosbag2 needed).

Reading, writing and processing (:mod:`.reader`, :mod:`.writer`, :mod:`.process`, :mod:`.info`,
:mod:`.plot`) never import rclpy; only :mod:`.play` and :mod:`.record` talk to live topics.
"""
