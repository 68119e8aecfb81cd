"""An operator command-line tool's ROS session (rovctl, bridgectl)."""

import contextlib
import os


@contextlib.contextmanager
def cli_session(prefix: str, namespace: str):
    """An operator command-line tool's ROS session (rovctl, bridgectl; their --domain-id is set
    before, rov_bringup.runs.use_domain): localhost discovery unless set, rclpy.init with the
    namespace remap, one node ``<prefix>_<pid>`` on a single-threaded executor -> (node,
    executor); torn down on exit."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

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
