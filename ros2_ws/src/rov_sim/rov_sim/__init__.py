"""Simulated Argus Mini-like ROV: plant (dynamics.py), sensors (sensors.py), ROS node (sim_node.py)."""
