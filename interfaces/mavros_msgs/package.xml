<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mavros_msgs</name>
  <version>2.12.0</version>
  <description>
    MAVROS messages (mavlink/mavros, ros2 branch, mavros_msgs). Upstream is triple-licensed GPLv3, LGPLv3 and BSD.
    A subset vendored by vtol_tracking (see interfaces/README.md); on a ROS 2 install use the
    upstream package instead.
  </description>
  <maintainer email="maintainers@vtol-tracking.invalid">vtol_tracking maintainers</maintainer>
  <license>BSD</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
