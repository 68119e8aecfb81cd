"""The command-source guard: which node's commands a subscriber obeys (the sim and the bridge
on ``thrusters/command``). The decision (``source_verdict``) and the name checks are pure;
``CommandSource`` asks the ROS graph through the node it is given and imports no rclpy.
"""

import math
import time

from rov_msgs_py.params import node_name_check  # noqa: F401  (the one definition)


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
