# Written for vtol_tracking (not upstream's build file): only the vendored .msg files, no tests.
cmake_minimum_required(VERSION 3.8)
project(px4_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/OffboardControlMode.msg"
  "msg/VehicleAngularVelocity.msg"
  "msg/VehicleAttitudeSetpoint.msg"
  "msg/VehicleCommand.msg"
  "msg/VehicleCommandAck.msg"
  "msg/VehicleOdometry.msg"
  "msg/VehicleStatus.msg"
  "msg/VehicleThrustSetpoint.msg"
  "msg/VehicleTorqueSetpoint.msg"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
