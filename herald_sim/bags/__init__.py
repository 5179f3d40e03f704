"""
rosbag2 (MCAP) bags of runs: writing (offline and for the recorder), reading back, replay.

Bags are written with rosbags' Jazzy typestore; ``reader`` needs no ROS at all, the
writers of live and offline bags share ``writer.BagWriter``.
"""
