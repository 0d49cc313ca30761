<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vtol_tracking</name>
  <version>0.1.0</version>
  <description>
    Velocity-free global trajectory tracking for VTOL UAVs (Abdessameud and Tayebi,
    Automatica 2010): a numpy core, rclpy nodes (trajectory generator, controller,
    rigid-body simulator, MCAP recorder) and bag tools.
  </description>
  <maintainer email="maintainers@vtol-tracking.invalid">vtol_tracking maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- the optional compiled law (vtol_tracking/core/_claw.c): without them the Python form runs -->
  <build_depend>python3-dev</build_depend>
  <build_depend>python3-setuptools</build_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
