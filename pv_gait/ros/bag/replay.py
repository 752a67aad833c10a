"""Republish a recorded run, as ``ros2 bag play`` would (the ``pv-gait replay`` command).

The recorded serialized bytes are published unchanged (raw), with the
original spacing of their receive times divided by ``rate``, optionally only
some topics, optionally in a loop. /clock is replayed from the bag, so nodes
with ``use_sim_time`` follow the recorded sim time. Publishers use each
topic's recorded offered QoS (reliable/best effort, volatile/transient local,
depth), so a replay is a drop-in source for the feature detector, the learner
or any subscriber.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

import yaml

from pv_gait.ros.bag.rosbag import BagError, bag_info, read_messages


def _qos_from_yaml(text: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    try:
        profile = (yaml.safe_load(text) or [{}])[0]
    except yaml.YAMLError:
        profile = {}
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if profile.get("history") in ("keep_all", 2) else HistoryPolicy.KEEP_LAST,
        depth=max(1, int(profile.get("depth", 10) or 10)),
        reliability=ReliabilityPolicy.BEST_EFFORT if profile.get("reliability") in ("best_effort", 2) else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if profile.get("durability") in ("transient_local", 1) else DurabilityPolicy.VOLATILE,
    )


def message_class(type_name: str) -> type:
    """The generated Python class of ``pkg/msg/Type``."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise BagError(f"not a message type name: {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f"message type {type_name} is not installed") from None


#: Default seconds between the writers seeing their readers and the first message.
MATCH_SETTLE = 0.25
#: Seconds the replay waits, after its last message, for the readers to acknowledge what it sent.
ACK_TIMEOUT = 5.0


def replay(bag: "str | Path", rate: float = 1.0, topics: "set[str] | None" = None, loop: bool = False,
           wait_for_subscribers: float = 2.0, quiet: bool = False, namespace: str = "",
           delay: float = MATCH_SETTLE) -> int:
    """Publish the bag's messages with their original timing; returns the number published.

    ``namespace``: publish topic T as ``<namespace>T`` (e.g. /replay/hexapod/odom), so that a
    live graph on the same domain receives nothing of the replay; "" keeps the recorded names.
    ``wait_for_subscribers``: seconds to wait until every topic has a matched subscriber before
    the first message (discovery on a loaded machine can take seconds); after that the replay
    starts anyway and says so on stderr (like ``ros2 bag play``, nobody listening is no error).
    ``delay``: seconds slept after that, before the first message (``ros2 bag play --delay``),
    so that the readers have matched the writers too."""
    import math

    import rclpy
    from rclpy.duration import Duration
    from rclpy.node import Node

    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"--rate must be a positive, finite number, got {rate}")
    for name, value in (("--wait-for-subscribers", wait_for_subscribers), ("--delay", delay)):
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number >= 0, got {value}")
    namespace = namespace.rstrip("/")
    if namespace and not namespace.startswith("/"):
        raise ValueError(f"--namespace must start with '/', got {namespace!r}")
    info = bag_info(bag)
    meta = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
    selected = set(meta) if not topics else set(topics)
    unknown = selected - set(meta)
    if unknown:
        raise BagError(f"topics not in the bag: {sorted(unknown)}; it has {sorted(meta)}")
    rclpy.init()
    node = Node("pv_gait_replay")
    published = 0
    try:
        pubs = {t: node.create_publisher(message_class(meta[t]["type"]), namespace + t,
                                         _qos_from_yaml(meta[t]["offered_qos_profiles"])) for t in selected}
        deadline = time.monotonic() + wait_for_subscribers
        while not (matched := all(p.get_subscription_count() for p in pubs.values())) \
                and time.monotonic() < deadline:
            time.sleep(0.05)  # let late joiners match before the first message
        # Discovery is asymmetric: a writer sees a reader before that reader has matched the
        # writer, and a volatile reader misses what is sent in between (the first messages).
        time.sleep(delay)
        if not matched and not quiet:
            lonely = sorted(namespace + t for t, p in pubs.items() if not p.get_subscription_count())
            print(f"pv-gait replay: no subscriber matched within {wait_for_subscribers:g} s on {lonely}; "
                  "publishing anyway", file=sys.stderr)
        while True:
            start_wall, start_bag = None, None
            for msg in read_messages(bag, selected):
                if start_wall is None:
                    start_wall, start_bag = time.perf_counter(), msg.log_time_ns
                due = start_wall + (msg.log_time_ns - start_bag) / 1e9 / rate
                ahead = due - time.perf_counter()
                if ahead > 0:
                    time.sleep(ahead)
                pubs[msg.topic].publish(msg.data)
                published += 1
            if not loop:
                break
        # A reliable writer destroyed at once can take its last messages with it: wait until the
        # readers have them (ros2 bag play's publishers outlive the playback the same way).
        unacked = sorted(namespace + t for t, p in pubs.items()
                         if not p.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT)))
        if unacked and not quiet:
            print(f"pv-gait replay: not every message on {unacked} was acknowledged within {ACK_TIMEOUT:g} s",
                  file=sys.stderr)
        if not quiet:
            print(f"replayed {published} messages from {bag} at rate {rate}")
        return published
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
