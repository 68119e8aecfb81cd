"""The recorder node's decisions, without rclpy (recorder_node.py does its ROS I/O; the file
format and the receive order are `mcap_record.py`). The node discovers the
topics of its namespace plus ``/clock``, ``/diagnostics`` and ``/rosout`` (the nodes' log
records, ``rcl_interfaces/msg/Log``; ``include_rosout: false`` leaves it out) from the graph
(every ``discovery_period_s`` of wall time, and whenever :meth:`discover` is called) and
subscribes to each with a *raw* subscription, depth
``QOS_RECORD`` and the reliability / durability its publishers offer (reliable only if every
publisher is, transient local only if every publisher is: what rosbag2 does).

The subscriptions are not on any executor: a taker thread takes the serialized CDR bytes from
all of them every ``poll_period_s`` (nothing is deserialized, no callback runs on the control
loop's executor), puts the batch in receive order (the middleware's receive timestamps) and
pushes it into the writer's bounded queue, which the same thread then writes (one thread
woken per batch: each wake-up takes the GIL from the loop, and on a loaded machine waiting for
the woken thread to be scheduled costs the loop more than its work); a full queue drops and
counts (``dropped``), and a
gap in a single-publisher topic's publication sequence numbers (the subscription's history
overran) is counted as ``lost``.

Times: ``log_time`` is the receive time: with ``log_time: clock`` (the default in a simulated
run, ``use_sim_time`` true) the sim time of the receipt, i.e. the newest ``/clock`` received
before the message (what a node's clock showed when it got it), so that a recording lines up
with the stamps and the --report; with ``receive`` (the default on system time, the vehicle)
the system receive time, as rosbag2. ``publish_time`` is the header stamp when the type starts
with one, else ``log_time``. ``/rosout``: a Log's ``stamp`` is the system time of the log call
(rcutils, whatever ``use_sim_time``), so with ``log_time: clock`` its publish_time is the log
time (the file keeps one time basis; the system time stays in the message).

``/rosout`` and the recorder's own log: the recorder logs at start (one line), when a topic
cannot be recorded (once per topic) and at shutdown, never per message or batch, so recording
its own records feeds nothing back (tests/graph/test_recording.py counts them).

Diagnostics: one ``DiagnosticStatus`` named ``<namespace>/recorder`` on ``/diagnostics`` every
``diagnostics_period_s`` (wall): received, written, dropped and lost (WARN when > 0), queue
depth and high-water mark, topics, bytes.
"""

import json
import os
import time
from typing import Iterable, Optional, Tuple

from rov_msgs_py import contract as c

#: topics a simulated run must have before the launcher releases the sim (``ready()``)
SIM_REQUIRED = (
    c.TOPIC_CLOCK,
    c.TOPIC_GROUND_TRUTH,
    c.TOPIC_ODOM_FILTERED,
    c.TOPIC_WRENCH,
    c.TOPIC_THRUSTER_CMD,
    c.TOPIC_DP_STATE,
    c.TOPIC_DP_ESTIMATES,
)
#: the nodes' log records (rcl_interfaces/msg/Log), recorded unless ``include_rosout`` is false
TOPIC_ROSOUT = '/rosout'
#: types whose first-field stamp is system time even in a simulated run (rcutils' log stamp)
SYSTEM_STAMPED = ('rcl_interfaces/msg/Log',)


def log_time_mode(param: str, use_sim_time: bool) -> str:
    """'clock' or 'receive': ``auto`` is clock with use_sim_time, else receive."""
    if param == 'auto':
        return 'clock' if use_sim_time else 'receive'
    return param


def output_path(override: Optional[str], param: str) -> str:
    """The MCAP file: the caller's, else the parameter's, else rov_<date>_<time>.mcap."""
    return os.path.abspath(override or param or time.strftime('rov_%Y%m%d_%H%M%S.mcap'))


class TopicFilter:
    """Which topics are recorded: those of the namespace, /clock, /diagnostics and (unless
    left out) /rosout."""

    def __init__(self, namespace: str, include_rosout: bool):
        self.prefix = namespace.rstrip('/') + '/'
        self.extra = {c.TOPIC_CLOCK, c.TOPIC_DIAGNOSTICS} | (
            {TOPIC_ROSOUT} if include_rosout else set()
        )

    def wanted(self, topic: str) -> bool:
        return topic.startswith(self.prefix) or topic in self.extra

    def absolute(self, names: Iterable[str]) -> set:
        """Contract names, relative ones in the namespace, as absolute topic names."""
        return {t if t.startswith('/') else self.prefix + t for t in names}


def record_policies(offered: list) -> Tuple[bool, bool]:
    """(reliable, transient local) for the subscription, from the publishers' offered profiles
    (dicts of policy names): each only if every publisher offers it, as rosbag2 does."""
    reliable = all(o['reliability'] == 'reliable' for o in offered)
    transient_local = all(o['durability'] == 'transient_local' for o in offered)
    return reliable, transient_local


def file_metadata(namespace: str, mode: str, run: Optional[dict]) -> dict:
    """The MCAP metadata of a recording: ``rov_dp`` (how it was recorded) and, given the facts
    of the run, ``rov_dp_run`` (JSON values)."""
    return {
        'rov_dp': dict(
            namespace=namespace,
            log_time='sim time of the receipt (newest /clock received before it)'
            if mode == 'clock'
            else 'system receive time',
            publish_time='header stamp, else log_time',
            recorder='rov_bringup.recorder_node',
        ),
        **({'rov_dp_run': json_values(run)} if run else {}),
    }


def json_values(d: dict) -> dict:
    """An MCAP metadata record: every value as JSON text."""
    return {k: json.dumps(v) for k, v in d.items()}


def status(stats: dict, error) -> Tuple[bool, str]:
    """(warn, message) of the recorder's diagnostics: WARN on a writer error or anything
    dropped or lost."""
    if error:
        return True, f'writer failed: {error}'
    if stats['dropped'] or stats['lost']:
        return True, f'{stats["dropped"]} dropped, {stats["lost"]} lost'
    return False, 'recording'


def summary(path: str, s: dict) -> str:
    """The one line printed when a recording is closed."""
    return (
        f'{path}: {s["written"]} messages on {s["channels"]} topics, {s["dropped"]} '
        f'dropped, {s["lost"]} lost, queue high-water {s["queue_max"]} of {s["queue_size"]}, '
        f'threads cpu {s["taker_cpu_s"] + s["writer_cpu_s"]:.2f} s'
    )
