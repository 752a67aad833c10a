"""A single-threaded executor for the hot path of the lockstep loop.

rclpy's ``SingleThreadedExecutor`` rebuilds its wait set from every entity of
every node on each ``spin_once`` (a node has a dozen parameter services
besides its subscriptions) and runs each callback as a ``Task`` wrapping two
coroutines. Measured in ``pv-gait bench``, that bookkeeping, not DDS, is most
of a lockstep step (docs/benchmarks.md). :class:`LeanExecutor` keeps the same
semantics for what the pv_gait nodes use -- subscriptions, timers, services,
guard conditions and waitables (QoS event handlers), one callback at a time
in the spinning thread -- but

- builds the wait set once and rebuilds it only when a node or an entity was
  added or removed (rclpy then triggers the executor's guard condition);
- after one wait, runs *every* ready callback, timers first, then
  subscriptions, services, guard conditions, waitables (the order of rclpy's
  executor), taking each message directly (``take_message``) and calling the
  callback with it, without a Task;
- looks at services (a node's parameter services: ``ros2 param``) and
  waitables (the QoS event handlers behind rclpy's "incompatible QoS" warnings,
  one per publisher and subscription) at most every ``EVENT_PERIOD`` s instead
  of on every wait: a request or an event stays ready until taken, so it is
  answered up to 0.1 s late but never lost, and a step of the lockstep loop
  (three waits in a container) does not pay for some 60 entities each time;
- runs a container's intra-process deliveries (pv_gait.ros.intra_process)
  after the callbacks that queued them;
- honours Ctrl-C / SIGTERM and ``rclpy.shutdown`` as rclpy's executor does
  (``ExternalShutdownException`` once the context is shut down).

Anything it does not serve itself (tasks created with ``create_task``,
clients waiting for responses) goes through the base class's path, so it is
a drop-in replacement.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Optional

from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec


def _run_coroutine(coro: Any) -> None:
    """Run a coroutine that never awaits anything pending (a callback made async) to completion."""
    try:
        coro.send(None)
    except StopIteration:
        return
    raise RuntimeError("a callback awaited a future; the lean executor runs callbacks to completion only")


class LeanExecutor(SingleThreadedExecutor):
    """``SingleThreadedExecutor`` with a wait set built once and callbacks called directly."""

    #: Seconds between two looks at the services and waitables (parameter requests, QoS events).
    EVENT_PERIOD = 0.1

    def __init__(self, *, context=None, local: Any = None) -> None:
        """``local``: a container's pv_gait.ros.intra_process.IntraProcess, whose queued deliveries
        run right after the callback that queued them, before the next wait."""
        super().__init__(context=context)
        self._local = local
        self._stale = True  # the wait set must be built (again) before the next wait
        self._wait_set: Any = None
        self._entities: dict[str, list] = {}
        self._next_events = 0.0  # time.monotonic() from which the waitables are waited on again

    def _rebuild(self) -> None:
        """Collect the entities of every node and size a wait set for them. rclpy wakes the
        executor (its guard condition) whenever a node gains or loses an entity."""
        nodes = self.get_nodes()
        subs = [s for n in nodes for s in n.subscriptions]
        timers = [t for n in nodes for t in n.timers]
        services = [s for n in nodes for s in n.services]
        clients = [c for n in nodes for c in n.clients]
        waitables = [w for n in nodes for w in n.waitables]
        guards = [g for n in nodes for g in n.guards] + [self._guard, self._sigint_gc]
        extra = [0, 0, 0, 0, 0, 0]  # waitables hold entities of their own (QoS events, and others)
        for w in waitables:
            count = w.get_num_entities()
            for k, n in enumerate((count.num_subscriptions, count.num_guard_conditions, count.num_timers,
                                   count.num_clients, count.num_services, count.num_events)):
                extra[k] += n
        self._wait_set = _rclpy.WaitSet(len(subs) + extra[0], len(guards) + extra[1], len(timers) + extra[2],
                                        len(clients) + extra[3], len(services) + extra[4], extra[5],
                                        self._context.handle)
        self._entities = {"subscription": subs, "timer": timers, "service": services, "client": clients,
                          "guard_condition": guards, "waitable": waitables}
        ws = self._wait_set
        # (add to the wait set, handle) of every entity, and (pointer, entity, handle) per kind: the
        # ``handle`` properties cost a Python call each, and a spin adds some 40 entities.
        adders = {"subscription": ws.add_subscription, "timer": ws.add_timer, "service": ws.add_service,
                  "client": ws.add_client, "guard_condition": ws.add_guard_condition}
        self._adds = [(adders[kind], x.handle) for kind in adders if kind != "service" for x in self._entities[kind]]
        self._adds_slow = [(adders["service"], x.handle) for x in self._entities["service"]]
        self._ready = {kind: [(x.handle.pointer, x, x.handle) for x in self._entities[kind]] for kind in adders}
        self._stale = False

    def _spin_once_impl(self, timeout_sec: "Optional[float]" = None,
                        wait_condition: Callable[[], bool] = lambda: False) -> None:
        if self._is_shutdown:
            return
        if self._local is not None and self._local.pending:  # published outside a callback (a node's start)
            self._local.run()
            return
        if self._tasks:  # tasks created with create_task: rclpy's own machinery runs them
            super()._spin_once_impl(timeout_sec, wait_condition)
            return
        if self._stale:
            self._rebuild()
        ws, e = self._wait_set, self._entities
        try:
            ws.clear_entities()
            for add, handle in self._adds:
                add(handle)
            slow = time.monotonic() >= self._next_events
            waitables = e["waitable"] if slow else ()
            if slow:
                for add, handle in self._adds_slow:
                    add(handle)
                for w in waitables:
                    w.add_to_wait_set(ws)
        except InvalidHandle:  # an entity was destroyed since the last rebuild
            self._stale = True
            return
        timeout_ns = timeout_sec_to_nsec(timeout_sec)
        if not slow and (e["waitable"] or e["service"]):  # wake up in time for the next look at them
            until = int((self._next_events - time.monotonic()) * 1e9)
            timeout_ns = max(0, until) if timeout_ns < 0 else min(timeout_ns, max(0, until))
        ws.wait(timeout_ns)
        if self._is_shutdown:
            return
        if not self._context.ok():
            raise ExternalShutdownException()
        if slow:
            self._next_events = time.monotonic() + self.EVENT_PERIOD
        self._dispatch(ws, e, slow)
        if self._local is not None:
            self._local.run()

    def _ready_entities(self, ws: Any, kind: str) -> list:
        """(entity, handle) of the entities of ``kind`` that the last wait found ready, in node order."""
        ready = ws.get_ready_entities(kind)
        return [(x, handle) for pointer, x, handle in self._ready[kind] if pointer in ready] if ready else []

    def _dispatch(self, ws: Any, e: dict[str, list], slow: bool) -> None:
        """Run every callback whose entity is ready, in rclpy's order of kinds."""
        for t, handle in self._ready_entities(ws, "timer"):
            if handle.is_timer_ready():
                self._call_timer(t, handle)
        for s, handle in self._ready_entities(ws, "subscription"):
            self._call_subscription(s, handle)
        for s, handle in self._ready_entities(ws, "service") if slow else ():
            request, header = handle.service_take_request(s.srv_type.Request)
            if header is not None:
                s.send_response(s.callback(request, s.srv_type.Response()), header)
        for g, _ in self._ready_entities(ws, "guard_condition"):
            if g is self._guard:  # nodes or tasks were added: rebuild before the next wait
                self._stale = True
            elif g.callback is not None:
                g.callback()
        if e["client"] and ws.get_ready_entities("client"):
            self._stale = True  # responses for clients: rclpy's path resolves their futures
            super()._spin_once_impl(0)
        for w in e["waitable"] if slow else ():
            if w.is_ready(ws):
                _run_coroutine(w.execute(w.take_data()))

    @staticmethod
    def _call_timer(timer: Timer, handle: Any) -> None:
        handle.call_timer()
        result = timer.callback()
        if hasattr(result, "send"):
            _run_coroutine(result)

    @staticmethod
    def _call_subscription(sub: Subscription, handle: Any) -> None:
        taken = handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return
        if sub._callback_type is Subscription.CallbackType.MessageOnly:
            result = sub.callback(taken[0])
        else:
            result = sub.callback(*taken)
        if hasattr(result, "send"):
            _run_coroutine(result)
