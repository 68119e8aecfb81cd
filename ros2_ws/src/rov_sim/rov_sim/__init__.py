"""Simulated Argus Mini-like ROV: plants (dynamics.py, plant6dof.py; names in plants.py), sensors
(sensors/), ROS node (sim_node.py)."""
