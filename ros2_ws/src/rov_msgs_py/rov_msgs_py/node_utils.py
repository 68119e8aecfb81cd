"""Small helpers shared by every node: declared, ranged, validated parameters and config lookup.

Usage in a node::

    SPECS = [
        Param('rate_hz', 100.0, 'output rate', lo=1.0, hi=1000.0),
        Param('gains', [1.0, 2.0], 'diagonal gains', length=2, lo=0.0),
        Param('mode', 'field', 'noise profile', choices=('none', 'field')),
    ]
    self.params = ParamSet(self, SPECS, on_change=self._apply)

``ParamSet`` declares every parameter with a ParameterDescriptor (description, range for
scalars, read_only where asked), checks each value set at run time (also through
``<node>/set_parameters``, i.e. ``ros2 param set``), and rejects a bad value with a reason while
the old value stays. ``on_change(name, value)`` may raise ValueError to reject as well.
"""
import contextlib
import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter


@dataclass
class Param:
    name: str
    default: Any
    description: str
    lo: Optional[float] = None
    hi: Optional[float] = None
    length: Optional[int] = None          # for arrays: required length (None = any >= 1)
    choices: Optional[Sequence[str]] = None
    read_only: bool = False
    validator: Optional[Callable[[Any], Optional[str]]] = None   # returns a reason or None

    def check(self, value) -> Optional[str]:
        """None if the value is acceptable, else the reason."""
        d = self.default
        if isinstance(d, bool):
            if not isinstance(value, bool):
                return f'{self.name} must be a bool'
        elif isinstance(d, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f'{self.name} must be a number'
            if not math.isfinite(float(value)):
                return f'{self.name} must be finite, got {value}'
            if isinstance(d, int) and not isinstance(value, int):
                return f'{self.name} must be an integer'
            r = self._range_reason(float(value))
            if r:
                return r
        elif isinstance(d, str):
            if not isinstance(value, str):
                return f'{self.name} must be a string'
            if self.choices is not None and value not in self.choices:
                return f'{self.name} must be one of {list(self.choices)}, got "{value}"'
        elif isinstance(d, (list, tuple)):
            try:
                vals = list(value)
            except TypeError:
                return f'{self.name} must be a list'
            if self.length is not None and len(vals) != self.length:
                return f'{self.name} needs {self.length} values, got {len(vals)}'
            if len(vals) == 0:
                return f'{self.name} must not be empty'
            if d and isinstance(d[0], (int, float)) and not isinstance(d[0], bool):
                for v in vals:
                    if isinstance(v, bool) or not isinstance(v, (int, float)):
                        return f'{self.name} must hold numbers'
                    if not math.isfinite(float(v)):
                        return f'{self.name} must be finite, got {vals}'
                    r = self._range_reason(float(v))
                    if r:
                        return r
        if self.validator is not None:
            return self.validator(value)
        return None

    def _range_reason(self, v: float) -> Optional[str]:
        if self.lo is not None and v < self.lo:
            return f'{self.name}: {v} is below the minimum {self.lo}'
        if self.hi is not None and v > self.hi:
            return f'{self.name}: {v} is above the maximum {self.hi}'
        return None

    def descriptor(self) -> ParameterDescriptor:
        desc = ParameterDescriptor(name=self.name, description=self.description,
                                   read_only=self.read_only)
        rng = []
        if self.lo is not None or self.hi is not None:
            rng.append(f'[{self.lo if self.lo is not None else "-inf"}, '
                       f'{self.hi if self.hi is not None else "inf"}]')
        if self.length is not None:
            rng.append(f'{self.length} values')
        if self.choices is not None:
            rng.append('one of ' + ', '.join(self.choices))
        desc.additional_constraints = '; '.join(rng)
        d = self.default
        if isinstance(d, float) and self.lo is not None and self.hi is not None:
            desc.floating_point_range = [FloatingPointRange(from_value=float(self.lo),
                                                            to_value=float(self.hi), step=0.0)]
        elif (isinstance(d, int) and not isinstance(d, bool) and self.lo is not None
              and self.hi is not None):
            desc.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi),
                                               step=1)]
        return desc


class ParamSet:
    """Declares, validates and exposes a node's parameters (see module docstring)."""

    def __init__(self, node, specs: Sequence[Param],
                 on_change: Optional[Callable[[str, Any], None]] = None):
        self._node = node
        self._specs = {s.name: s for s in specs}
        self._on_change = on_change
        self._values = {}
        for s in specs:
            default = list(s.default) if isinstance(s.default, tuple) else s.default
            try:
                p = node.declare_parameter(s.name, default, s.descriptor())
            except (InvalidParameterValueException, InvalidParameterTypeException) as e:
                node.get_logger().error(
                    f'parameter {s.name}: the configured value is invalid ({e}); '
                    f'using the default {default}')
                p = node.declare_parameter(s.name, default, s.descriptor(), ignore_override=True)
            v = p.value
            reason = s.check(v)
            if reason:
                node.get_logger().error(f'parameter {reason}; using default {default}')
                v = default
            self._values[s.name] = list(v) if isinstance(v, (list, tuple)) else v
        node.add_on_set_parameters_callback(self._on_set)

    def __getitem__(self, name):
        return self._values[name]

    def _on_set(self, params):
        staged = {}
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue        # use_sim_time and other ROS-owned parameters
            v = p.value
            if isinstance(v, (list, tuple)) or hasattr(v, 'tolist'):
                v = list(v)
            reason = spec.check(v)
            if spec.read_only:
                reason = f'{p.name} is read-only at run time'
            if reason:
                self._node.get_logger().warn(f'rejected parameter: {reason}')
                return SetParametersResult(successful=False, reason=reason)
            staged[p.name] = v
        old = dict(self._values)
        for name, v in staged.items():
            self._values[name] = v
            if self._on_change is not None:
                try:
                    self._on_change(name, v)
                except ValueError as e:
                    self._values = old
                    self._node.get_logger().warn(f'rejected parameter {name}: {e}')
                    return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def set_quietly(self, name: str, value):
        """Set a parameter from inside the node (e.g. the latched setpoint) through ROS."""
        self._node.set_parameters([Parameter(name, value=value)])


def find_config(package: str, filename: str) -> str:
    """Path of a config file: the installed share directory first (colcon), then the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        p = os.path.join(get_package_share_directory(package), 'config', filename)
        if os.path.exists(p):
            return p
    except Exception:        # noqa: BLE001  (not installed / AMENT_PREFIX_PATH unset)
        pass
    here = os.path.dirname(os.path.abspath(__file__))
    src = os.path.dirname(os.path.dirname(here))           # ros2_ws/src
    p = os.path.join(src, package, 'config', filename)
    if os.path.exists(p):
        return p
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
    """Entry-point body for `ros2 run`: init, build the node, spin one (lean) single-threaded
    executor (rov_msgs_py.executor) until Ctrl-C or SIGTERM, then ``on_shutdown()`` (e.g. zero
    thrust) while the context is still valid, destroy and shut down cleanly."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from rov_msgs_py.executor import make_executor
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = install_stop_handlers()
    node = None
    try:
        node = node_factory()
        ex = make_executor()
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


try:
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.node import Node as _Node
except ImportError:       # pragma: no cover
    _Node = object


class LeanNode(_Node):
    """rclpy Node whose publishers and subscriptions skip the default QoS-event handlers.

    rclpy attaches two event handlers (incompatible QoS, incompatible type) to every publisher
    and subscription, and the executor re-adds each of them to its wait set on every wake-up:
    measured here, they are about a third of the in-process loop's time. Our internal streams
    all use the contract's QoS, so they do without; user-facing inputs (`dp/setpoint`) pass
    ``event_callbacks=SubscriptionEventCallbacks()`` to keep the incompatible-QoS warning, and
    the remote peer of any mismatch still reports it on its side.
    """

    def create_publisher(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks', PublisherEventCallbacks(use_default_callbacks=False))
        return super().create_publisher(*args, **kwargs)

    def create_subscription(self, *args, **kwargs):
        kwargs.setdefault('event_callbacks',
                          SubscriptionEventCallbacks(use_default_callbacks=False))
        return super().create_subscription(*args, **kwargs)


def create_sensor_publishers(node):
    """The contract's four sensor topics, as the simulator and the hardware bridge publish them:
    -> (dvl, usbl, pressure, compass) publishers (types, names and QoS of rov_msgs_py.contract)."""
    from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
    from sensor_msgs.msg import FluidPressure, Imu

    from rov_msgs_py import contract as c
    return (node.create_publisher(TwistWithCovarianceStamped, c.TOPIC_DVL, c.QOS_SENSOR),
            node.create_publisher(PoseWithCovarianceStamped, c.TOPIC_USBL, c.QOS_SENSOR),
            node.create_publisher(FluidPressure, c.TOPIC_PRESSURE, c.QOS_SENSOR),
            node.create_publisher(Imu, c.TOPIC_COMPASS, c.QOS_SENSOR))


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
