"""Checks of an MCAP recording of a run (scripts/bench_recording.py): every message decodes, every
topic of the suite is in it, and the metrics scripts/plot.py computes from it equal the run's
report."""

import math
import os
import time

from rov_msgs_py import contract as c

#: the topics of a one-process simulated run (every publisher of the suite; thrusters/applied
#: only exists with --multiprocess)
SUITE_TOPICS = (
    c.TOPIC_DVL,
    c.TOPIC_USBL,
    c.TOPIC_PRESSURE,
    c.TOPIC_COMPASS,
    c.TOPIC_GROUND_TRUTH,
    c.TOPIC_ODOM_FILTERED,
    c.TOPIC_WRENCH,
    c.TOPIC_THRUSTER_CMD,
    c.TOPIC_ACHIEVED_WRENCH,
    c.TOPIC_SETPOINT,
    c.TOPIC_DP_ENABLED,
    c.TOPIC_DP_STATE,
    c.TOPIC_DP_ESTIMATES,
    c.TOPIC_THRUSTERS_ENABLED,
    c.TOPIC_THRUSTER_HEALTH,
    c.TOPIC_CLOCK,
    c.TOPIC_DIAGNOSTICS,
    '/rosout',  # the nodes' log records (the recorder's include_rosout, default true)
)
#: the --report keys that scripts/plot.py reproduces
METRIC_KEYS = (
    'metrics_from_s',
    'samples',
    'ne_mean_m',
    'ne_std_m',
    'ne_max_m',
    'down_rms_m',
    'heading_rms_deg',
    'thrust_saturation_fraction',
    'thrust_absmax',
    'l2',
    'iae',
    'ref_samples',
    'checkpoints',
    'psi_hat',
)


def full_topic(t: str, ns: str = c.DEFAULT_NAMESPACE) -> str:
    return t if t.startswith('/') else f'{ns}/{t}'


def check_recording(path: str) -> dict:
    """Decode every message with mcap-ros2-support; counts per topic, topics missing."""
    from mcap_ros2.reader import read_ros2_messages

    counts, errors = {}, 0
    t0 = time.monotonic()
    for m in read_ros2_messages(path):
        counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
        if m.ros_msg is None:
            errors += 1
    from mcap.reader import make_reader

    with open(path, 'rb') as f:
        s = make_reader(f).get_summary()
    channels = {ch.topic for ch in s.channels.values()}
    chunks = s.chunk_indexes
    return dict(
        decoded=sum(counts.values()),
        decode_s=time.monotonic() - t0,
        errors=errors,
        counts=dict(sorted(counts.items())),
        channels=sorted(channels),
        missing=[t for t in map(full_topic, SUITE_TOPICS) if t not in channels],
        without_messages=sorted(channels - set(counts)),
        schema_encodings=sorted({sc.encoding for sc in s.schemas.values()}),
        message_encodings=sorted({ch.message_encoding for ch in s.channels.values()}),
        chunks=len(chunks),
        compression=sorted({ci.compression for ci in chunks}),
        bytes=os.path.getsize(path),
    )


def compare_metrics(report: dict, plotted: dict, tol: float = 1e-6) -> dict:
    worst, bad = 0.0, []

    def cmp(k, x, y):
        nonlocal worst
        if isinstance(x, dict):
            for kk in set(x) | set(y or {}):
                cmp(f'{k}.{kk}', x.get(kk), (y or {}).get(kk))
        elif isinstance(x, list):
            if not isinstance(y, list) or len(x) != len(y):
                bad.append(k)
                return
            for j, (u, v) in enumerate(zip(x, y)):
                cmp(f'{k}[{j}]', u, v)
        elif isinstance(x, (int, float)) and isinstance(y, (int, float)):
            d = abs(float(x) - float(y))
            worst = max(worst, d if math.isfinite(d) else math.inf)
            if not d <= tol:
                bad.append(k)
        elif x != y:
            bad.append(k)

    for k in METRIC_KEYS:
        cmp(k, report.get(k), plotted.get(k))
    return dict(max_abs_diff=worst, mismatched=bad, keys=list(METRIC_KEYS), tol=tol)
