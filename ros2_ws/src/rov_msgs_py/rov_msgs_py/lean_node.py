"""The production node base class (``LeanNode``) and the publishers several nodes share
(``HealthPublisher``, ``create_sensor_publishers``)."""

from rov_msgs_py.instrumentation import CallbackTimes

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
        timing = self._callback_times()
        if timing is not None:
            return timing.wrap(callback, what, self)

        def live(*a):
            if self._destroyed:
                return None
            return callback(*a)

        return live

    def _callback_times(self):
        """The benchmark's CallbackTimes of this node, None unless ROV_CALLBACK_TIMES_DIR is set
        (checked at each callback's creation: rclpy's Node creates some before ours)."""
        timing = self.__dict__.get('callback_times')
        if timing is None:
            timing = CallbackTimes.from_env()
            if timing is not None:
                self.__dict__['callback_times'] = timing
        return timing

    def clock_ns(self) -> int:
        """The node clock's time in integer nanoseconds: ``get_clock().now().nanoseconds`` in
        one rcl call (``now()`` builds a Time object around it: measured 5 us against 1). A
        callback reads it once and hands the value on."""
        handle = self.__dict__.get('_clock_handle')
        if handle is None:
            handle = self.__dict__['_clock_handle'] = self.get_clock().handle
        return handle.get_now().nanoseconds

    def log_at(self, level: str, text: str) -> None:
        """Log ``text`` at ``level`` ('info', 'warn', anything else: error): the ``log``
        callback the pure cores take (AllocatorCore, OperatorCore)."""
        log = self.get_logger()  # one call site per severity (rclpy keys its logger by it)
        if level == 'info':
            log.info(text)
        elif level == 'warn':
            log.warn(text)
        else:
            log.error(text)

    def destroy_node(self):
        self._destroyed = True
        timing = self.__dict__.get('callback_times')
        if timing is not None:
            timing.dump(self.get_name())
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
