"""The simulator's plant registry: the names the sim node's ``plant`` parameter takes (pure, no
ROS), for the node, the launcher and the scripts alike."""

#: the paper's 4-DOF model (eqs. 1-2) with a constant current force: rov_sim.dynamics
PAPER4DOF = 'paper4dof'
#: Fossen's 6-DOF model with thruster dynamics and a current velocity: rov_sim.plant6dof
SIXDOF = '6dof'
PLANTS = (PAPER4DOF, SIXDOF)
DEFAULT_PLANT = PAPER4DOF
