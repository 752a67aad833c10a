"""Bags: rosbag2-compatible MCAP storage, decoding into the step log, and replay."""
