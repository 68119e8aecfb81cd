"""Small helpers shared by every node: declared, ranged, validated parameters and config lookup.

Usage in a node::

    SPECS = [
        Param('rate_hz', 100.0, 'output rate', lo=1.0, hi=1000.0),
        Param('gains', [1.0, 2.0], 'diagonal gains', length=2, lo=0.0),
        Param('mode', 'field', 'noise profile', choices=('none', 'field')),
        Param('depth_min', 0.0, 'shallowest depth (m)', lo=0.0),
        Param('depth_max', 100.0, 'deepest depth (m)', lo=0.0),
    ]
    CHECKS = [CrossCheck(('depth_min', 'depth_max'), lambda v: None if v['depth_min'] <
                         v['depth_max'] else 'depth_min must be below depth_max')]
    self.params = ParamSet(self, SPECS, on_change=self._apply, cross_checks=CHECKS)

``ParamSet`` declares every parameter with a ParameterDescriptor (description, range for
scalars, read_only where asked) and validates every set at run time (``set_parameters``,
``set_parameters_atomically``, and the ``<node>/set_parameters*`` services, i.e.
``ros2 param set``) in two phases:

1. *Validate* (rclpy's on-set callback): each value against its ``Param`` (type, length, range,
   choices, ``validator``), then every ``CrossCheck`` that names a parameter being set, on the
   staged full set (the current values with the new ones). Nothing changes in this phase: a
   rejection (also one of rclpy's own checks: read-only, type, range, an undeclared name) is
   logged as a warning with its reason and returned in the SetParametersResult, and all the
   old values stay, with their effects.
2. *Apply* (rclpy's post-set callback, only after the whole set succeeded): the values are
   stored, then ``on_change(name, value)`` runs for each of them, with every new value of the
   set already readable through ``params[name]``. ``on_change`` must not fail: anything that
   can fail belongs in a ``validator`` or a ``CrossCheck``.

At start-up a configured value that fails its check, or a failing start-up ``CrossCheck``,
raises :class:`ParamConfigError` (one line: node, parameter, value, reason): a node never runs
on a value that was asked for and refused, nor on a default in its place. ``spin_node`` prints
that line and exits 2. Integers where a double is declared are taken as doubles, at start-up
and at run time (``params.coerce``). The declarations themselves (``Param``, ``CrossCheck``)
and the check of a whole run's parameter files live in the pure ``rov_msgs_py.params``.
"""

import contextlib
import json
import math
import os
import time
from typing import Any, Callable, Optional, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterNotDeclaredException,
)
from rclpy.parameter import Parameter

from rov_msgs_py.params import (  # noqa: F401 (re-exported)
    CrossCheck,
    Param,
    coerce,
    node_name_check,
    plain,
)


def descriptor(spec: Param) -> ParameterDescriptor:
    """The rclpy ParameterDescriptor of a Param: description, read_only, the range in words
    (additional_constraints) and, for a scalar with both bounds, the numeric range."""
    desc = ParameterDescriptor(
        name=spec.name, description=spec.description, read_only=spec.read_only
    )
    desc.additional_constraints = spec.constraints()
    d = spec.default
    if isinstance(d, float) and spec.lo is not None and spec.hi is not None:
        desc.floating_point_range = [
            FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi), step=0.0)
        ]
    elif (
        isinstance(d, int)
        and not isinstance(d, bool)
        and spec.lo is not None
        and spec.hi is not None
    ):
        desc.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return desc


class ParamConfigError(ValueError):
    """A configured value (parameter file, ``-p``, overrides) that fails its declaration or a
    start-up cross check: the node does not start. ``str()`` is one line naming the node, the
    parameter, the value and why."""

    def __init__(self, node: str, name: str, value, reason: str):
        self.node, self.name, self.value, self.reason = node, name, value, reason
        super().__init__(f'{node}: parameter {name} = {value!r}: {reason}')


def _one_line(e: Exception) -> str:
    return ' '.join(str(e).split())


class ParamSet:
    """Declares, validates and exposes a node's parameters (see module docstring).

    ``on_change(name, value)`` applies a value after the set succeeded (must not fail);
    ``cross_checks``: CrossCheck list, validated with the per-parameter checks."""

    def __init__(
        self,
        node,
        specs: Sequence[Param],
        on_change: Optional[Callable[[str, Any], None]] = None,
        cross_checks: Sequence[CrossCheck] = (),
    ):
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._on_change = on_change
        self._cross = list(cross_checks)
        for cc in self._cross:
            unknown = [n for n in cc.names if n not in self._specs]
            if unknown:
                raise ValueError(f'CrossCheck names undeclared parameters {unknown}')
        self._values = {}
        defaults = {}
        fqn = node.get_fully_qualified_name()
        overrides = getattr(node, '_parameter_overrides', {})
        for s in specs:
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            defaults[s.name] = default
            if s.name in overrides:  # integers where doubles are declared: the doubles
                v0 = plain(overrides[s.name].value)
                v1 = coerce(s, v0)
                reason = s.check(v1)  # before rclpy's declaration: the reason in our words
                if reason:
                    raise ParamConfigError(fqn, s.name, v1, reason)
                if v1 is not v0:
                    overrides[s.name] = Parameter(s.name, value=v1)
            try:
                p = node.declare_parameter(s.name, default, descriptor(s))
            except (InvalidParameterValueException, InvalidParameterTypeException) as e:
                v = overrides[s.name].value if s.name in overrides else default
                raise ParamConfigError(fqn, s.name, plain(v), _one_line(e)) from None
            v = plain(p.value)
            reason = s.check(v)
            if reason:
                raise ParamConfigError(fqn, s.name, v, reason)
            self._values[s.name] = v
        for cc in self._cross:
            if not cc.at_start:
                continue
            if cc.check(dict(defaults)) is not None:
                raise ValueError(f'the defaults of {list(cc.names)} fail their own check')
            reason = cc.check(dict(self._values))
            if reason:
                raise ParamConfigError(
                    fqn, ','.join(cc.names), [self._values[n] for n in cc.names], reason
                )
        node.add_pre_set_parameters_callback(self._log_descriptor_rejection)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def __getitem__(self, name):
        return self._values[name]

    @property
    def specs(self) -> tuple:
        """The Param specs, in declaration order."""
        return tuple(self._specs.values())

    def _reject(self, reason: str) -> SetParametersResult:
        self._node.get_logger().warn(f'rejected parameter: {reason}')
        return SetParametersResult(successful=False, reason=reason)

    def _log_descriptor_rejection(self, params):
        """Pre-set callback. rclpy checks each value against its descriptor (read-only, type,
        range) and refuses an undeclared name before the on-set callback runs, and returns
        that rejection without any log line: log it here (with rclpy's reason). Integers set
        where doubles are declared (``ros2 param set K1 "[1, 1, 1, 10]"``) pass on as doubles;
        the list passes otherwise unchanged."""
        node = self._node
        params = [self._coerced(p) for p in params]
        for p in params:
            if not node.has_parameter(p.name):
                if getattr(node, '_allow_undeclared_parameters', False):
                    continue
                self._reject(str(ParameterNotDeclaredException(p.name)))
                break  # rclpy raises at the first undeclared name
            d = node.describe_parameter(p.name)
            reason = None
            if d.read_only:
                reason = f'Trying to set a read-only parameter: {p.name}.'
            elif not d.dynamic_typing and p.type_ == Parameter.Type.NOT_SET:
                reason = 'Static parameter cannot be undeclared'
            elif not d.dynamic_typing and p.type_.value != d.type:
                reason = (
                    f"Wrong parameter type, expected '{Parameter.Type(d.type)}' got '{p.type_}'"
                )
            else:
                rng = None
                if p.type_ == Parameter.Type.DOUBLE and d.floating_point_range:
                    rng = d.floating_point_range[0]
                elif p.type_ == Parameter.Type.INTEGER and d.integer_range:
                    rng = d.integer_range[0]
                if rng is not None:
                    lo = min(rng.from_value, rng.to_value)
                    hi = max(rng.from_value, rng.to_value)
                    v = p.value
                    edge = math.isclose(v, lo, rel_tol=node.PARAM_REL_TOL) or math.isclose(
                        v, hi, rel_tol=node.PARAM_REL_TOL
                    )
                    if not edge and not lo < v < hi:
                        reason = f'Parameter {p.name} out of range Min: {lo}, Max: {hi}, value: {v}'
            if reason:
                self._reject(reason)
                break  # rclpy stops at the first rejection as well
        return list(params)

    def _coerced(self, p: Parameter) -> Parameter:
        spec = self._specs.get(p.name)
        if spec is None or p.type_ not in (Parameter.Type.INTEGER, Parameter.Type.INTEGER_ARRAY):
            return p
        v = coerce(spec, plain(p.value))
        return p if v is p.value else Parameter(p.name, value=v)

    def _validate(self, params) -> SetParametersResult:
        """On-set callback: per-parameter checks, then the cross checks on the staged full set.
        Changes nothing (see the module docstring)."""
        staged = dict(self._values)
        changed = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue  # use_sim_time and other ROS-owned parameters
            v = plain(p.value)
            reason = f'{p.name} is read-only at run time' if spec.read_only else spec.check(v)
            if reason:
                return self._reject(reason)
            staged[p.name] = v
            changed.add(p.name)
        for cc in self._cross:
            if cc.at_run_time and changed.intersection(cc.names):
                reason = cc.check(dict(staged))
                if reason:
                    return self._reject(reason)
        return SetParametersResult(successful=True)

    def _apply(self, params):
        """Post-set callback (the whole set succeeded): store every value, then on_change."""
        changed = []
        for p in params:
            if p.name in self._specs:
                self._values[p.name] = plain(p.value)
                changed.append(p.name)
        if self._on_change is None:
            return
        for name in changed:
            try:
                self._on_change(name, self._values[name])
            except Exception as e:  # noqa: BLE001  (a validation gap: the value is stored)
                self._node.get_logger().error(
                    f'parameter {name}: applying {self._values[name]} failed after it was '
                    f'accepted ({type(e).__name__}: {e}); validate it in a check instead'
                )

    def set_quietly(self, name: str, value):
        """Set a parameter from inside the node (e.g. the latched setpoint) through ROS."""
        self._node.set_parameters([Parameter(name, value=value)])


def resolve_node_name(name: str, namespace: str) -> str:
    """Fully qualified name of ``name`` (relative names resolve in ``namespace``); '' stays ''."""
    if not name or name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name


#: the node name rmw_dds_common reports for a publisher whose participant's node information has
#: not been discovered yet (for a few milliseconds after it appears)
UNRESOLVED_NODE_NAME = '_NODE_NAME_UNKNOWN_'


def source_verdict(source: str, expected: str, publishers, unresolved: bool = False):
    """CommandSource's decision (pure): None to accept a message that names ``source`` as its
    sender, else the reason. ``expected``: the trusted node's fully qualified name ('' = accept
    all); ``publishers``: fully qualified names of the nodes the graph shows publishing;
    ``unresolved``: the graph also shows a publisher whose node name is not known yet, which may
    be the expected node (a message naming it then passes: its first commands arrive before its
    name, and ignoring them cost the lockstep a timeout at every start across processes)."""
    if not expected:
        return None
    if source != expected:
        return f'sent by {source or "an unnamed publisher"}, not {expected}'
    if source not in publishers and not unresolved:
        return f'claims to be {expected}, which does not publish on the topic'
    return None


class CommandSource:
    """Accepts the messages of one topic only from one expected publisher node (the sim and the
    bridge on ``thrusters/command``; docs/architecture.md, Safety layers).

    rclpy 7.1 (Jazzy) does not hand the publisher's gid to a subscription (its MessageInfo holds
    the timestamps and the sequence numbers only), so a message names its sender:
    ``header.frame_id`` is the publishing node's fully qualified name
    (``convert.thruster_command_to_msg(..., source=node.get_fully_qualified_name())``). A
    message passes (:meth:`accept`) when it names the expected node and the ROS graph shows
    that node publishing on the topic; everything else is ignored, counted (``rejected``) and
    logged (throttled) with the publishers the graph knows besides the expected one
    (``foreign``, refreshed at most every ``GRAPH_MIN_PERIOD_S`` when a message fails, and
    every ``GRAPH_PERIOD_S``, when a new foreign publisher also gets one warning). This guards
    against mistakes (a second allocator under another name, ``ros2 topic pub``, a test
    script); a node that copies the name, or is named like the allocator, is not caught. A
    publisher whose node name the graph does not know yet (``UNRESOLVED_NODE_NAME``, the first
    milliseconds after it appears) is neither warned about nor counted as foreign, and while one
    is there a message naming the expected node passes.
    A re-started allocator (new gid, same name) passes at once. ``expected`` '' disables the
    check (every message passes)."""

    GRAPH_MIN_PERIOD_S = 0.2
    GRAPH_PERIOD_S = 1.0

    def __init__(self, node, topic: str, expected: str, log_period_s: float = 2.0):
        self._node = node
        self.topic = node.resolve_topic_name(topic)
        self.expected = resolve_node_name(expected, node.get_namespace())
        self.log_period_s = log_period_s
        self.accepted = 0
        self.rejected = 0
        self.last_rejected = ''  # the name the last ignored message gave ('' = none)
        self.last_rejected_t = None  # time.monotonic() of it
        self.foreign = ()  # other publishers on the topic (fully qualified), last look-up
        self._publishers = frozenset()
        self._unresolved = False
        self._graph_t = -math.inf
        self._warned = frozenset()

    @property
    def enabled(self) -> bool:
        return bool(self.expected)

    def refresh(self):
        """Look the topic's publishers up in the graph now."""
        self._graph_t = time.monotonic()
        names = set()
        for e in self._node.get_publishers_info_by_topic(self.topic):
            names.add(resolve_node_name(e.node_name, e.node_namespace or '/'))
        unresolved = {n for n in names if UNRESOLVED_NODE_NAME in n}
        self._unresolved = bool(unresolved)
        self._publishers = frozenset(names - unresolved)
        self.foreign = tuple(sorted(self._publishers - {self.expected}))
        new = set(self.foreign) - self._warned
        if new:
            self._node.get_logger().warning(
                f'foreign publisher(s) on {self.topic}: {", ".join(sorted(new))}; only '
                f'{self.expected} is obeyed'
            )
        self._warned = frozenset(self.foreign)

    def accept(self, source: str) -> bool:
        """True if a command whose header names ``source`` (its frame_id) comes from the
        expected node."""
        if not self.expected:
            self.accepted += 1
            return True
        now = time.monotonic()
        if now - self._graph_t >= self.GRAPH_PERIOD_S:
            self.refresh()
        reason = source_verdict(source, self.expected, self._publishers, self._unresolved)
        if reason and now - self._graph_t >= self.GRAPH_MIN_PERIOD_S:
            self.refresh()  # a publisher the last look-up did not know yet
            reason = source_verdict(source, self.expected, self._publishers, self._unresolved)
        if reason is None:
            self.accepted += 1
            return True
        self.rejected += 1
        self.last_rejected = source
        self.last_rejected_t = now
        self._node.get_logger().warning(
            f'ignored a {self.topic} message {reason} (other publishers: '
            f'{", ".join(self.foreign) or "none known"}; {self.rejected} ignored)',
            throttle_duration_sec=self.log_period_s,
        )
        return False


def find_config(package: str, filename: str) -> str:
    """Path of a config file of ``package``.

    Run from the source tree (``scripts/``, the tests, the editable install of the bootstrap),
    the source tree's ``<package>/config`` is used, so an edited YAML takes effect at once; an
    installed package (colcon) finds its share directory through the ament index."""
    here = os.path.dirname(os.path.abspath(__file__))
    pkg_root = os.path.dirname(here)  # ros2_ws/src/rov_msgs_py, if source
    if os.path.exists(os.path.join(pkg_root, 'package.xml')):
        p = os.path.join(os.path.dirname(pkg_root), package, 'config', filename)
        if os.path.exists(p):
            return p
    try:
        from ament_index_python.packages import get_package_share_directory

        p = os.path.join(get_package_share_directory(package), 'config', filename)
        if os.path.exists(p):
            return p
    except Exception:  # noqa: BLE001  (not installed / AMENT_PREFIX_PATH unset)
        pass
    raise FileNotFoundError(f'config {filename} of package {package} not found')


def install_stop_handlers():
    """SIGINT/SIGTERM set a flag instead of tearing the context down, so nodes can still
    publish on the way out (the allocator and the bridge send zero thrust). Returns the flag
    list (non-empty once a signal arrived)."""
    import signal

    stop = []

    def _handler(signum, _frame):
        stop.append(signum)

    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    return stop


def shutdown_nodes(nodes):
    """Call each node's ``on_shutdown()`` (while the context is still valid), then destroy it."""
    for n in nodes:
        hook = getattr(n, 'on_shutdown', None)
        if hook is not None:
            try:
                hook()
            except Exception as e:  # noqa: BLE001
                print(f'{n.get_name()}: on_shutdown failed: {e}', flush=True)
    for n in nodes:
        try:
            n.destroy_node()
        except Exception:  # noqa: BLE001
            pass


def spin_node(node_factory, args=None):
    """Entry-point body for `ros2 run`: init, build the node, spin one single-threaded executor
    (rov_msgs_py.executor.node_process_executor_kind: the EventsExecutor, the EKF's the
    LeanExecutor, unless ROV_EXECUTOR)
    until Ctrl-C or SIGTERM, then ``on_shutdown()`` (e.g. zero thrust) while the context is still
    valid, destroy and shut down cleanly."""
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from rov_msgs_py.executor import make_executor, node_process_executor_kind

    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as e:  # noqa: BLE001  (rclpy's RCLError: a parameter file rcl refuses)
        print(f'[ERROR] {_one_line(e)}', file=sys.stderr, flush=True)
        sys.exit(2)
    stop = install_stop_handlers()
    node = None
    try:
        try:
            node = node_factory()
        except ParamConfigError as e:
            print(f'[ERROR] {e}; not started', file=sys.stderr, flush=True)
            sys.exit(2)
        ex = make_executor(node_process_executor_kind(node.get_name()))
        ex.add_node(node)
        while rclpy.ok() and not stop:
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            import time

            node.get_logger().info(f'process CPU time {time.process_time():.2f} s')
            shutdown_nodes([node])
        if rclpy.ok():
            rclpy.shutdown()


#: environment variable naming a directory: the latency probes of the sim and the allocator
#: (StampLog) write there at shutdown (scripts/bench_graph.py)
STAMP_LOG_ENV = 'ROV_STAMP_LOG_DIR'
#: a directory: every LeanNode times its subscription and timer callbacks and writes
#: <dir>/<node name>.json when destroyed (LeanNode._timed; scripts/bench_graph.py)
CALLBACK_TIMES_ENV = 'ROV_CALLBACK_TIMES_DIR'


class StampLog:
    """Latency probe: ``mark(stamp_ns)`` records (frame stamp, CLOCK_MONOTONIC ns) the first time
    a stamp is seen, when the environment variable ``ROV_STAMP_LOG_DIR`` names a directory
    (else it does nothing, at the cost of one attribute test). ``flush()`` (at node shutdown)
    writes ``<dir>/<name>.csv``. CLOCK_MONOTONIC is one clock for every process of the machine,
    so the sim's and the allocator's files of a --multiprocess run can be joined on the stamp."""

    MAX_ROWS = 2_000_000

    def __init__(self, name: str):
        d = os.environ.get(STAMP_LOG_ENV, '')
        self.path = os.path.join(d, f'{name}.csv') if d else None
        self.enabled = self.path is not None
        self._rows = []
        self._last = None

    def mark(self, stamp_ns: int):
        if not self.enabled or stamp_ns == self._last or len(self._rows) >= self.MAX_ROWS:
            return
        self._last = stamp_ns
        self._rows.append((stamp_ns, time.monotonic_ns()))

    def flush(self):
        if not self.enabled or not self._rows:
            return
        with open(self.path, 'w') as f:
            f.write('stamp_ns,monotonic_ns\n')
            f.writelines(f'{a},{b}\n' for a, b in self._rows)
        self._rows = []


class Throttle:
    """Log throttling per key: ``ok(key)`` is True at most once per ``period_s`` for each key
    (rclpy's ``throttle_duration_sec`` is per call site, so one line shared by several sensors
    lets the noisiest one hide the others). ``suppressed(key)`` counts the lines skipped since
    the last one let through, for the "(N more)" of the next line. ``clock`` returns seconds
    (default: time.monotonic, wall time like rclpy's throttle)."""

    def __init__(self, period_s: float, clock: Optional[Callable[[], float]] = None):
        import time

        self.period_s = float(period_s)
        self._clock = clock or time.monotonic
        self._last = {}
        self._skipped = {}

    def ok(self, key) -> bool:
        now = self._clock()
        last = self._last.get(key)
        if last is not None and now - last < self.period_s:
            self._skipped[key] = self._skipped.get(key, 0) + 1
            return False
        self._last[key] = now
        return True

    def suppressed(self, key) -> int:
        """Lines of `key` skipped since the last one let through (reset by this call)."""
        return self._skipped.pop(key, 0)

    def note(self, key) -> str:
        """'' or ' (N similar lines suppressed)' for the line `ok(key)` just let through."""
        n = self.suppressed(key)
        return f' ({n} similar lines suppressed)' if n else ''


try:
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.node import Node as _Node
except ImportError:  # pragma: no cover
    _Node = object


class LeanNode(_Node):
    """rclpy Node whose publishers and subscriptions skip the default QoS-event handlers.

    rclpy attaches two event handlers (incompatible QoS, incompatible type) to every publisher
    and subscription, and the executor re-adds each of them to its wait set on every wake-up:
    measured here, they are about a third of the in-process loop's time. Our internal streams
    all use the contract's QoS, so they do without; user-facing inputs (`dp/setpoint`) pass
    ``event_callbacks=SubscriptionEventCallbacks()`` to keep the incompatible-QoS warning, and
    the remote peer of any mismatch still reports it on its side.

    Its subscription and timer callbacks do not run once ``destroy_node()`` was called: rclpy's
    EventsExecutor can still dispatch an event that a removed node had queued, and the
    callback's publish then raised ``InvalidHandle`` out of the executor's spin (seen when a
    test destroys the controller mid-run, as a crash looks to the others).
    """

    _destroyed = False

    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks', PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, msg_type, topic, callback, *args, **kwargs):
        kwargs.setdefault(
            'event_callbacks', SubscriptionEventCallbacks(use_default_callbacks=False)
        )
        live = self._live(callback, topic)
        return super().create_subscription(msg_type, topic, live, *args, **kwargs)

    def create_timer(self, timer_period_sec, callback, *args, **kwargs):
        live = self._live(callback, f'timer {timer_period_sec:g} s')
        return super().create_timer(timer_period_sec, live, *args, **kwargs)

    def _live(self, callback, what: str):
        if os.environ.get(CALLBACK_TIMES_ENV):
            return self._timed(callback, what)

        def live(*a):
            if self._destroyed:
                return None
            return callback(*a)

        return live

    def _timed(self, callback, what: str):
        """``live`` that also records each call's wall time in ``callback_times`` (with
        ROV_CALLBACK_TIMES_DIR set: scripts/bench_graph.py's per-node breakdown)."""
        times = self.__dict__.setdefault('callback_times', {})
        name = f'{what} {getattr(callback, "__qualname__", "").split(".")[-1]}'
        while name in times:
            name += "'"
        acc = times[name] = []
        clock = time.perf_counter_ns

        def live(*a):
            if self._destroyed:
                return None
            t0 = clock()
            try:
                return callback(*a)
            finally:
                acc.append(clock() - t0)

        return live

    def destroy_node(self):
        self._destroyed = True
        times = self.__dict__.get('callback_times')
        if times:  # <dir>/<node name>.json: {callback: [ns of each call]}
            path = os.path.join(os.environ[CALLBACK_TIMES_ENV], f'{self.get_name()}.json')
            with open(path, 'w') as f:
                json.dump(times, f)
        return super().destroy_node()


class HealthPublisher:
    """The node's health on /diagnostics: ``health_fn() -> rov_msgs_py.health.Health`` is
    called once per ``health.PERIOD_S`` of the node's clock (sim time in a simulated run) and
    published as the status ``<namespace>/<node name>`` (``publish()`` sends one at once)."""

    def __init__(self, node, health_fn):
        from diagnostic_msgs.msg import DiagnosticArray

        from rov_msgs_py import contract as c
        from rov_msgs_py import health

        self._node = node
        self._fn = health_fn
        self._array = DiagnosticArray
        self.name = f'{node.get_namespace().rstrip("/")}/{node.get_name()}'
        self._pub = node.create_publisher(DiagnosticArray, c.TOPIC_DIAGNOSTICS, c.QOS_DIAGNOSTICS)
        node.create_timer(health.PERIOD_S, self.publish)

    def publish(self):
        from rov_msgs_py.convert import health_to_status

        arr = self._array()
        arr.header.stamp = self._node.get_clock().now().to_msg()
        arr.status = [health_to_status(self.name, self._fn())]
        self._pub.publish(arr)


def create_sensor_publishers(node):
    """The contract's four sensor topics, as the simulator and the hardware bridge publish them:
    -> (dvl, usbl, pressure, compass) publishers (types, names and QoS of rov_msgs_py.contract)."""
    from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
    from sensor_msgs.msg import FluidPressure, Imu

    from rov_msgs_py import contract as c

    return (
        node.create_publisher(TwistWithCovarianceStamped, c.TOPIC_DVL, c.QOS_SENSOR),
        node.create_publisher(PoseWithCovarianceStamped, c.TOPIC_USBL, c.QOS_SENSOR),
        node.create_publisher(FluidPressure, c.TOPIC_PRESSURE, c.QOS_SENSOR),
        node.create_publisher(Imu, c.TOPIC_COMPASS, c.QOS_SENSOR),
    )


@contextlib.contextmanager
def cli_session(prefix: str, namespace: str, domain_id: Optional[int] = None):
    """An operator command-line tool's ROS session (rovctl, bridgectl): ROS_DOMAIN_ID (if
    given), localhost discovery unless set, rclpy.init with the namespace remap, one node
    ``<prefix>_<pid>`` on a single-threaded executor -> (node, executor); torn down on exit."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    if domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init(args=['--ros-args', '-r', f'__ns:={namespace}'])
    node = Node(f'{prefix}_{os.getpid()}')
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
