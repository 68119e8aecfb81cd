# The net cage's sim-only shape and deformation (rov_sim/net.py; the model: docs/net.md).
# The cage's centre, radius and depth (the weight ring) come from the site file
# (rov_msgs_py/config/site.yaml); the controller never reads this file.
net:
  bottom: flat              # flat | cone (a cone from the weight ring down to a tip)
  cone_depth_m: 0.0         # cone: depth of the tip below the ring (m), > 0
  deformation: true         # false: the net keeps its shape whatever the current
  lean_ref_speed_m_s: 0.7   # current speed at which the net leans 45 deg (tan(lean) = (U/U_ref)^2)
  max_lean_deg: 30.0        # cap on the lean
