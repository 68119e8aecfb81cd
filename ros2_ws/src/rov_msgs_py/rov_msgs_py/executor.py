"""The suite's executors (rclpy 7.1, Jazzy): which one spins the nodes, and a leaner
SingleThreadedExecutor.

``make_executor()`` returns the in-process suite's default, rclpy's C++ ``EventsExecutor``
(``rclpy.experimental``): it takes messages, timers and services from an event queue filled by
the middleware's listeners, so it neither rebuilds a wait set per wake-up nor walks every entity
of every node; callbacks run in the order their events arrived (publish order in one process).
Measured (docs/results/graph.md, scripts/bench_graph.py): the in-process suite about twice as
fast as with the LeanExecutor below, lockstep deterministic (the same run at --speed 0 and 1,
run after run: tests/graph/test_executor.py). Its callback order differs from the wait-set
executors' (those run a node's /clock before its sensors, it runs them in arrival order); as
the sim publishes a frame's sensors in the filter's same-stamp order (contract
SENSOR_FUSION_ORDER), the closed loop is the same bit for bit all the same. A node in its own
process (--multiprocess, ``ros2 run``) runs on it too, but the EKF
(:func:`node_process_executor_kind`).
``ROV_EXECUTOR`` =
``events`` | ``lean`` | ``stock`` chooses another one (e.g. to compare), and every script that
spins nodes takes the same three names.

LeanExecutor
------------

rclpy's executor rebuilds its wait set on every wake-up and enters a context manager for every
subscription, timer, service and client handle while doing so; the in-process DP graph has about
150 such entities and wakes about five times per 20 ms frame, so that bookkeeping was a third of
the loop's wall time. `LeanExecutor` is rclpy's own `SingleThreadedExecutor` with the wait-set
build of `Executor._wait_for_ready_callbacks` rewritten without the per-handle context managers
(they only guard against other threads destroying a handle during the wait, which cannot happen
on a single thread) and with set look-ups for the ready entities. Scheduling order and semantics
are unchanged: timers, then subscriptions, guard conditions, clients and services, node by node.
Measured on the 40 s station-keeping run: 8.7 s -> 5.4 s wall, bit-identical results
(`tests/graph/test_executor.py` checks the equivalence).

If the installed rclpy lacks the private members this relies on, `make_executor()` falls back to
the stock `SingleThreadedExecutor`.
"""

import os
from typing import Optional

from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
    TimeoutObject,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities

_REQUIRED = (
    '_tasks',
    '_tasks_lock',
    '_make_handler',
    '_take_timer',
    '_take_subscription',
    '_take_guard_condition',
    '_take_client',
    '_take_service',
    '_take_waitable',
    '_guard',
    '_sigint_gc',
    '_is_shutdown',
    '_clock',
    '_context',
    'can_execute',
)


class LeanExecutor(SingleThreadedExecutor):
    """SingleThreadedExecutor with a cheaper wait-set build (see the module docstring)."""

    def _wait_for_ready_callbacks(self, timeout_sec=None, nodes=None, condition=lambda: False):
        timeout_timer = None
        timeout_nsec = timeout_sec_to_nsec(
            timeout_sec.timeout if isinstance(timeout_sec, TimeoutObject) else timeout_sec
        )
        if timeout_nsec > 0:
            timeout_timer = Timer(None, None, timeout_nsec, self._clock, context=self._context)
        yielded_work = False
        while not yielded_work and not self._is_shutdown and not condition():
            nodes_to_use = nodes if nodes is not None else self.get_nodes()
            with self._tasks_lock:
                tasks = list(self._tasks)
            if tasks:
                for task, entity, node in reversed(tasks):
                    if (
                        not task.executing()
                        and not task.done()
                        and (node is None or node in nodes_to_use)
                    ):
                        yielded_work = True
                        yield task, entity, node
                with self._tasks_lock:
                    self._tasks = [
                        t for t in self._tasks if not t[0].done() and not t[0].cancelled()
                    ]
            subs, timers, clients, services, guards, waitables = [], [], [], [], [], []
            ce = self.can_execute
            for node in nodes_to_use:
                subs += [s for s in node.subscriptions if ce(s)]
                timers += [t for t in node.timers if ce(t)]
                clients += [c for c in node.clients if ce(c)]
                services += [s for s in node.services if ce(s)]
                waitables += [w for w in node.waitables if ce(w)]
                for gc in node.guards:
                    if ce(gc):
                        if gc._executor_triggered:
                            gc.trigger()
                        guards.append(gc)
            if timeout_timer is not None:
                timers.append(timeout_timer)
            guards.append(self._guard)
            guards.append(self._sigint_gc)
            ec = NumberOfEntities(len(subs), len(guards), len(timers), len(clients), len(services))
            for w in waitables:
                ec += w.get_num_entities()
            ws = _rclpy.WaitSet(
                ec.num_subscriptions,
                ec.num_guard_conditions,
                ec.num_timers,
                ec.num_clients,
                ec.num_services,
                ec.num_events,
                self._context.handle,
            )
            ws.clear_entities()
            for s in subs:
                ws.add_subscription(s.handle)
            for c in clients:
                ws.add_client(c.handle)
            for s in services:
                ws.add_service(s.handle)
            for t in timers:
                ws.add_timer(t.handle)
            for g in guards:
                ws.add_guard_condition(g.handle)
            for w in waitables:
                w.add_to_wait_set(ws)
            ws.wait(timeout_nsec)
            if self._is_shutdown:
                raise ShutdownException()
            if not self._context.ok():
                raise ExternalShutdownException()
            subs_ready = set(ws.get_ready_entities('subscription'))
            guards_ready = set(ws.get_ready_entities('guard_condition'))
            timers_ready = set(ws.get_ready_entities('timer'))
            clients_ready = set(ws.get_ready_entities('client'))
            services_ready = set(ws.get_ready_entities('service'))
            for gc in guards:
                if gc.handle.pointer in guards_ready:
                    gc._executor_triggered = True
            for node in nodes_to_use:
                for wt in node.waitables:
                    if wt in waitables and wt.is_ready(ws):
                        if wt.callback_group.can_execute(wt):
                            yielded_work = True
                            yield self._make_handler(wt, node, self._take_waitable), wt, node
            for node in nodes_to_use:
                if timers_ready:
                    for tmr in node.timers:
                        if (
                            tmr.handle.pointer in timers_ready
                            and tmr.handle.is_timer_ready()
                            and tmr.callback_group.can_execute(tmr)
                        ):
                            yielded_work = True
                            yield self._make_handler(tmr, node, self._take_timer), tmr, node
                if subs_ready:
                    for sub in node.subscriptions:
                        if sub.handle.pointer in subs_ready and sub.callback_group.can_execute(sub):
                            yielded_work = True
                            yield self._make_handler(sub, node, self._take_subscription), sub, node
                for gc in node.guards:
                    if gc._executor_triggered and gc.callback_group.can_execute(gc):
                        yielded_work = True
                        yield self._make_handler(gc, node, self._take_guard_condition), gc, node
                if clients_ready:
                    for cl in node.clients:
                        if cl.handle.pointer in clients_ready and cl.callback_group.can_execute(cl):
                            yielded_work = True
                            yield self._make_handler(cl, node, self._take_client), cl, node
                if services_ready:
                    for srv in node.services:
                        if srv.handle.pointer in services_ready and srv.callback_group.can_execute(
                            srv
                        ):
                            yielded_work = True
                            yield self._make_handler(srv, node, self._take_service), srv, node
            if timeout_nsec == 0 or (
                timeout_timer is not None and timeout_timer.handle.pointer in timers_ready
            ):
                raise TimeoutException()
        if self._is_shutdown:
            raise ShutdownException()
        if condition():
            raise ConditionReachedException()


#: the executors make_executor() knows; the first is the default
EXECUTORS = ('events', 'lean', 'stock')


def default_executor_kind() -> str:
    """``ROV_EXECUTOR`` from the environment when it names one of EXECUTORS, else 'events'."""
    kind = os.environ.get('ROV_EXECUTOR', '').strip().lower()
    return kind if kind in EXECUTORS else EXECUTORS[0]


#: the executor of a node in its own process (spin_node: --multiprocess, `ros2 run`)
NODE_PROCESS_EXECUTOR = 'events'


#: node processes that run on another executor than NODE_PROCESS_EXECUTOR. The EKF: in its own
#: process, rclpy 7.1.6's EventsExecutor now and then does not fire its 50 Hz sim-time output
#: timer for a /clock tick (the timer that starts every frame's ack chain): measured with latency
#: probes in every node, the EKF had no tick for the frame that timed out (0.25 s without an ack,
#: "stepping anyway") while its /clock arrived, in about 3 of 5 short --multiprocess runs; a
#: second /clock of the same time did not make it fire. On the LeanExecutor: 0 of 11 runs, and
#: the same 60 s run took 9.0-9.3 s of wall time against 9.2-9.9 s (docs/results/quiet_runs.md).
NODE_PROCESS_EXECUTOR_BY_NODE = {'ekf': 'lean'}


def node_process_executor_kind(node_name: Optional[str] = None) -> str:
    """``ROV_EXECUTOR`` when set, else the node's entry of NODE_PROCESS_EXECUTOR_BY_NODE, else
    NODE_PROCESS_EXECUTOR (the EventsExecutor, like the in-process suite). Measured
    (docs/results/graph.md, scripts/graph_floor.py): the graph with
    callbacks that do no work runs across processes at about 4x real time with the LeanExecutor
    in every node process and at 12-20x with the EventsExecutor, and its real-time latency p99
    halves; the suite itself goes about 1.5x faster. Node processes used to keep the
    LeanExecutor because, with the EventsExecutor under CPU load, the EKF's sim-time output fell
    behind the simulator while DP was off (a 2 sim-s odometry gap at the engage, ne_mean 1.65 m):
    the allocator's idle timer acked those frames alone, so nothing held the sim back. On
    simulated time the controller now answers every odometry with a zero wrench while DP is off
    and the allocator acks that (controller_node, allocator_node): the lockstep waits for the EKF
    in every frame. Ten 60-120 s runs beside one or two CPU hogs then gave ne_mean within 1 % of
    the one-process run (docs/results/README.md)."""
    kind = os.environ.get('ROV_EXECUTOR', '').strip().lower()
    if kind in EXECUTORS:
        return kind
    return NODE_PROCESS_EXECUTOR_BY_NODE.get(node_name, NODE_PROCESS_EXECUTOR)


def make_executor(kind: Optional[str] = None):
    """An executor of the given kind (None: :func:`default_executor_kind`): 'events' (rclpy's
    C++ EventsExecutor), 'lean' (LeanExecutor) or 'stock' (SingleThreadedExecutor). A kind this
    rclpy lacks falls back to the next one (events -> lean -> stock)."""
    kind = default_executor_kind() if kind is None else kind
    if kind not in EXECUTORS:
        raise ValueError(f'executor {kind!r}: one of {", ".join(EXECUTORS)}')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # pragma: no cover (an rclpy without it)
            kind = 'lean'
        else:
            return EventsExecutor()
    if kind == 'lean':
        ex = LeanExecutor()
        if all(hasattr(ex, a) for a in _REQUIRED):
            return ex
        ex.shutdown()
    return SingleThreadedExecutor()


def executor_kind(ex) -> str:
    """The EXECUTORS name of an executor made by make_executor()."""
    if isinstance(ex, LeanExecutor):
        return 'lean'
    if isinstance(ex, SingleThreadedExecutor):
        return 'stock'
    return 'events'
