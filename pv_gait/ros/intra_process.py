"""Intra-process delivery between the nodes of one container (ROS 2 composition).

rclcpp's component containers hand a message from a publisher to the
subscriptions of the same process without DDS (``use_intra_process_comms``);
rclpy has no such transport, so in ``pv_gait_container`` every message of the
lockstep loop used to go through Fast DDS even between the container's own
nodes: serialised once, then taken and deserialised once per reader, in the
container's one thread (docs/ros_speed.md: that message work is the loop's
limit). :class:`IntraProcess` does for the container what rclcpp does:

- a topic is *local* when a node of the container publishes it
  (``STEP_OUTPUTS`` of the node classes); its subscriptions in the container
  are registered here instead of in DDS, and get the publisher's message
  object itself;
- the publishers of local topics still publish to DDS, so every other
  process (a recorder, a watcher, a viewer) sees the same traffic, with the
  same QoS; ``get_subscription_count()`` counts the local readers too;
- a delivery is queued, and the executor (pv_gait.ros.lean_executor) runs
  the queue in order right after the callback that published, before it
  waits again: a message reaches every local reader before its publisher
  can publish on that topic again (each node publishes only from its
  callbacks), so the nodes may keep re-using their message objects. A
  publish of an object still queued is refused loudly
  (:class:`DeliveryError`) rather than delivered changed.

Subscriptions that watch a run (``monitor``) or take serialised bytes
(``raw``: the recorder) stay on DDS. A local topic takes no messages from
outside the container: in the contract each loop topic has one publisher.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

from pv_gait.ros import contract

#: The topics of a lockstep step: the candidates for local delivery.
LOOP_TOPICS = frozenset({contract.JOINT_STATES, contract.ODOMETRY, contract.STABILITY, contract.FEATURES,
                         contract.LEG_COMMANDS})


class DeliveryError(RuntimeError):
    """A message object was published again before every local reader had it."""


class IntraProcess:
    """The local topics of one container, their readers and the queue of deliveries."""

    def __init__(self, topics: Iterable[str]) -> None:
        self.topics = frozenset(topics) & LOOP_TOPICS
        self.readers: dict[str, list[Callable[[Any], None]]] = {t: [] for t in self.topics}
        self._queue: deque[tuple[Callable[[Any], None], Any]] = deque()
        self._queued: dict[int, int] = {}  # id(message) -> deliveries not yet made (the queue keeps it alive)
        self.delivered = 0

    def subscribe(self, topic: str, callback: Callable[[Any], None]) -> None:
        """Register a reader of the local ``topic``."""
        self.readers[topic].append(callback)

    def publish(self, topic: str, msg: Any) -> None:
        """Queue ``msg`` for every local reader of ``topic``."""
        readers = self.readers[topic]
        if not readers:
            return
        key = id(msg)
        if key in self._queued:
            raise DeliveryError(f"{topic}: a message was published again before every local reader took it "
                                "(a node changed a message object still in the intra-process queue)")
        self._queued[key] = len(readers)
        self._queue.extend((callback, msg) for callback in readers)

    @property
    def pending(self) -> bool:
        """True while deliveries are queued."""
        return bool(self._queue)

    def run(self) -> None:
        """Make every queued delivery, in order, including those the callbacks queue meanwhile."""
        queue, queued = self._queue, self._queued
        while queue:
            callback, msg = queue.popleft()
            key = id(msg)
            left = queued[key] - 1
            if left:
                queued[key] = left
            else:
                del queued[key]
            self.delivered += 1
            callback(msg)


class LocalPublisher:
    """A DDS publisher of a local topic that also queues each message for the local readers."""

    def __init__(self, publisher: Any, topic: str, local: IntraProcess) -> None:
        self._publisher, self._topic, self._local = publisher, topic, local

    def publish(self, msg: Any) -> None:
        """Publish to DDS (the other processes) and to the local readers."""
        self._publisher.publish(msg)
        self._local.publish(self._topic, msg)

    def get_subscription_count(self) -> int:
        """Readers in DDS plus local readers."""
        return self._publisher.get_subscription_count() + len(self._local.readers[self._topic])

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)


class LocalSubscription:
    """What ``node_support.subscription`` returns for a local reader: its topic."""

    def __init__(self, topic: str) -> None:
        self.topic_name = topic


#: The delivery of the process, while a container with intra-process delivery runs.
_active: "IntraProcess | None" = None


def active() -> "IntraProcess | None":
    """The process's intra-process delivery, or None (separate processes, or turned off)."""
    return _active


def activate(local: "IntraProcess | None") -> None:
    """Install ``local`` for the nodes built from now on (None: none)."""
    global _active
    _active = local


def step_outputs(factories: Iterable[Any]) -> set[str]:
    """The loop topics the node classes ``factories`` publish (their ``STEP_OUTPUTS``)."""
    return {t for f in factories for t in getattr(f, "STEP_OUTPUTS", ())}
