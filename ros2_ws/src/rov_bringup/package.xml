<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rov_bringup</name>
  <version>0.1.0</version>
  <description>Start-up and operation of the ROV DP suite: the launcher (launcher, suite, launch_bridge) and its runs (runs, campaigns), scenarios and metrics (mission), the operator node, the MCAP recorder node (recorder_node, mcap_record), the rovctl and bridgectl CLIs, and the fake ROV for bench rehearsals of the bridge.</description>
  <maintainer email="dev@rov-dp.example">ROV DP developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rov_msgs_py</exec_depend>
  <exec_depend>rov_sim</exec_depend>
  <exec_depend>rov_ekf</exec_depend>
  <exec_depend>rov_dp_controller</exec_depend>
  <exec_depend>rov_bridge</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- live views (console_node, foxglove_node): PyPI foxglove-sdk and aiohttp -->
  <exec_depend>python3-aiohttp</exec_depend>
  <exec_depend>foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- campaigns, tuning, the measuring scripts' figures and checks (rov_bringup.campaigns,
       results, graph_floor, recording_check, console_browser) -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>optuna-pip</exec_depend>
  <exec_depend>dask-distributed-pip</exec_depend>
  <exec_depend>mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-selenium</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
