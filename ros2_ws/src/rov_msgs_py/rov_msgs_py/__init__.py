"""rov_msgs_py: the interface contract of the ROV DP suite (names, QoS, frames, conversions)."""
