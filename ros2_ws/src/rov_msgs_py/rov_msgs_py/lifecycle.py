"""A node process's life: start-up (``spin_node``, the ``ros2 run`` entry point), the stop
signals, and the shutdown hooks (zero thrust) that run while the context is still valid."""

from rov_msgs_py.param_node import ParamConfigError, one_line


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
        print(f'[ERROR] {one_line(e)}', file=sys.stderr, flush=True)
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
