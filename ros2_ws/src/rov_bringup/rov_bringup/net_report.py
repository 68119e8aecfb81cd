"""The net section of a run's report (issue 28; pure): from the sim's ground_truth/net and the
EKF's net/relative and net/locked as the operator receives them. Present only when the run has
the net (a run without it has no ``net`` key: its report is unchanged).

Samples are keyed by their stamp (ground_truth/net carries its time as its first value), so the
estimate is compared with the truth of its own frame whatever order the callbacks ran in; only
stamps before the end (the ground truth that ended the run) count, so both engines count the
same.

Fields: ``truth_frames``, ``distance_min_m`` (the body origin to the net, truth), ``contacts``
(entries into the sim's contact clearance), ``estimates`` (net/relative messages), ``locks`` /
``losses`` (net/locked changes), ``distance_err_rms_m`` / ``distance_err_max_m`` (estimate
minus truth at the same stamp), ``rel_heading_mean_deg``.
"""

import math

from rov_msgs_py import contract as c

_I = {k: i for i, k in enumerate(c.NET_TRUTH_LABELS)}


class NetReport:
    def __init__(self):
        self.truth = {}  # t -> distance_m
        self.contacts = {}  # t -> contacts so far
        self.estimates = {}  # t -> (distance, rel_heading)
        self.locks = 0
        self.losses = 0

    def on_truth(self, values):
        t = float(values[_I['t']])
        self.truth[t] = float(values[_I['distance_m']])
        self.contacts[t] = int(values[_I['contacts']])

    def on_relative(self, t: float, d: float, r: float):
        self.estimates[float(t)] = (float(d), float(r))

    def on_locked(self, locked: bool):
        if locked:
            self.locks += 1
        else:
            self.losses += 1

    def report(self, t_end: float) -> dict:
        ts = sorted(t for t in self.truth if t < t_end)
        es = sorted(t for t in self.estimates if t < t_end)
        err = [self.estimates[t][0] - self.truth[t] for t in es if t in self.truth]
        out = dict(
            truth_frames=len(ts),
            distance_min_m=min((self.truth[t] for t in ts), default=None),
            contacts=self.contacts[ts[-1]] if ts else 0,
            estimates=len(es),
            locks=self.locks,
            losses=self.losses,
            distance_err_rms_m=math.sqrt(sum(e * e for e in err) / len(err)) if err else None,
            distance_err_max_m=max((abs(e) for e in err), default=None),
            rel_heading_mean_deg=(
                math.degrees(sum(self.estimates[t][1] for t in es) / len(es)) if es else None
            ),
        )
        return out
