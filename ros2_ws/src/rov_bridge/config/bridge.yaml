# Placeholder for the hardware bridge node (issue 6); no node exists yet.
# Example of what is expected to go here once the node is written:
#
# /**/bridge:
#   ros__parameters:
#     dvl_host: 192.168.194.95      # Water Linked A50, TCP port 16171
#     dvl_port: 16171
#     usbl_serial: /dev/ttyUSB0     # Kongsberg $PSIMSSB
#     water_density: 1029.0         # kg/m^3 (997 fresh, 1029 salt) for Bar30 depth
/**/bridge:
  ros__parameters: {}
