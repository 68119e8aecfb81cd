# Gamepad mapping of the dp_controller's `joy` input (sensor_msgs/Joy from the stock `joy`
# package): which axis drives which stick, which button is the deadman and which buttons switch
# modes. Indices follow the joy package's game_controller_node (SDL layout: axes 0 left X,
# 1 left Y, 2 right X, 3 right Y, 4 / 5 triggers; buttons 0 A, 1 B, 2 X, 3 Y, 4 back, 6 start,
# 9 left shoulder, 10 right shoulder, 11-14 d-pad); joy_node orders them by device: check with
# `ros2 topic echo /rov/joy` and edit. The joy driver gives left and up as positive.
#
# axes: surge (forward +), sway (starboard +), heave (down +), yaw (clockwise from above +), each
#   {index, scale}: stick = scale * axes[index], clipped to [-1, 1]; index -1 = not used.
# deadman: the button to hold while flying (-1 = none): released, all four sticks are zero.
# buttons: action -> button index, fired when the button is pressed (not while it is held);
#   actions: off, manual, assisted, station (dp at the braking stop point), hold (dp/hold),
#   depth_hold and heading_hold (toggle the auto-depth / auto-heading of manual and assisted).
axes:
  surge: {index: 1, scale: 1.0}
  sway: {index: 0, scale: -1.0}
  heave: {index: 3, scale: -1.0}
  yaw: {index: 2, scale: -1.0}
deadman: 9
buttons:
  assisted: 0
  hold: 1
  manual: 2
  station: 3
  "off": 4   # quoted: YAML 1.1 reads a bare off as false
  depth_hold: 11
  heading_hold: 13
