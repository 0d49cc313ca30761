"""The controller through MAVROS: controller + mavros_bridge (+ trajectory_generator). MAVROS
itself is started on its own (ros2 launch mavros px4.launch fcu_url:=...).

    ros2 launch vtol_tracking mavros.launch.py config:=mavros.yaml
    ros2 launch vtol_tracking mavros.launch.py config:=mavros.yaml sim:=true duration:=20

Arguments
  config        params file or a bare name in share/vtol_tracking/config (default: mavros.yaml)
  namespace     ROS namespace of the vehicle's nodes (default: none)
  pose_topic    the controller's pose (default: /mavros/local_position/pose)
  imu_topic     the controller's gyro (default: /mavros/imu/data)
  trajectory    true: also run the trajectory generator (default: true)
  sim           true: the simulator stands in for PX4 + MAVROS (autopilot.type mavros; its
                pose and imu are the controller's, not remapped), simulated time (default: false)
  mode          with sim: lockstep | realtime (default: the config's)
  duration      with sim: simulated seconds, then the launch ends (default: 0 = until Ctrl-C)
  controller_cpus  the controller's cpu_affinity, a taskset list ('1', '0,2') (default: '')
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration

from launch import LaunchDescription
from vtol_tracking.launch_support import bridge_nodes


def _nodes(context):
    return bridge_nodes(context, LaunchConfiguration, 'mavros_bridge')


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'config', default_value='mavros.yaml', description='params file'
            ),
            DeclareLaunchArgument('namespace', default_value='', description='ROS namespace'),
            DeclareLaunchArgument(
                'pose_topic',
                default_value='/mavros/local_position/pose',
                description="the controller's pose source",
            ),
            DeclareLaunchArgument(
                'imu_topic', default_value='/mavros/imu/data', description='gyro source'
            ),
            DeclareLaunchArgument(
                'trajectory', default_value='true', description='also run trajectory_generator'
            ),
            DeclareLaunchArgument(
                'sim', default_value='false', description='the simulator stands in for MAVROS'
            ),
            DeclareLaunchArgument('mode', default_value='', description='with sim: lockstep'),
            DeclareLaunchArgument(
                'duration', default_value='0', description='with sim: simulated seconds'
            ),
            DeclareLaunchArgument(
                'controller_cpus',
                default_value='',
                description="the controller's cpu_affinity (a taskset list), e.g. '1'",
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
