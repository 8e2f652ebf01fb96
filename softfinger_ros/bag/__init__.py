"""rosbag2-compatible MCAP bag tooling built on ``mcap`` (no rosbag2 needed).

Reading, writing and processing (:mod:`.reader`, :mod:`.writer`, :mod:`.process`, :mod:`.info`,
:mod:`.plot`, :mod:`.schemas`, :mod:`.qos`, and the CDR codec :mod:`softfinger_ros.cdr` they share
with the nodes) never import rclpy; only :mod:`.play`,
:mod:`.record` and their shared :mod:`.live` talk to live topics.
"""
