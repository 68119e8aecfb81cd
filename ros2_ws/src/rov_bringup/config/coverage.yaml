# The coverage node (rov_bringup/coverage_node.py; ranges in rov_bringup/coverage_live.py):
# the camera coverage of the net as an azimuth x depth map on net/coverage
# (nav_msgs/OccupancyGrid, frame net_cylinder: x = R * azimuth, y = depth, 100 = seen) and its
# seen fraction on net/coverage_fraction. The launcher starts it when the forward DVL is on.
/**/coverage:
  ros__parameters:
    site_file: ''                   # the site's cage ('' = rov_msgs_py/config/site.yaml)
    azimuth_deg: [-180.0, 180.0]    # the mapped sector (deg from North, clockwise)
    depth_m: [0.0, 0.0]             # its depths (m); [0, 0] = the cage's whole depth
    resolution_m: 0.25              # cell side along the net and in depth (m)
    camera_rate_hz: 5.0             # camera frames per sim second
    publish_rate_hz: 1.0            # map and fraction per sim second
    hfov_deg: 70.0                  # the camera (rov_bringup/net/coverage.py CameraModel)
    vfov_deg: 50.0
    max_range_m: 3.0
    max_incidence_deg: 60.0
    camera_mount_m: [0.0, 0.0, 0.0]
    use_net_estimate: true          # place the camera by net/relative (only while locked)
    max_net_age_s: 1.0
