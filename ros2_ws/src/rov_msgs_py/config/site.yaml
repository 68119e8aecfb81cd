# The site the vehicle works in, read by the controller (geofence), the console and Foxglove.
# A cylindrical net cage in map_ned (m): centre (N, E), radius, depth of the net bottom.
# Setpoints, paths and survey legs must lie inside radius - margin and above depth - margin;
# manual and assisted stick commands toward the net fade to zero over fade_m before that line.
cage:
  centre_n: 0.0
  centre_e: 0.0
  radius_m: 25.0
  depth_m: 20.0
  margin_m: 2.0
  fade_m: 1.0
