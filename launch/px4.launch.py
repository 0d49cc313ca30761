"""The controller on PX4 over uXRCE-DDS: controller + px4_bridge (+ trajectory_generator).

    ros2 launch vtol_tracking px4.launch.py config:=px4_thrust_torque.yaml
    ros2 launch vtol_tracking px4.launch.py config:=px4_attitude.yaml namespace:=uav1
    ros2 launch vtol_tracking px4.launch.py config:=px4_thrust_torque.yaml \
        pose_topic:=/vrpn_mocap/uav1/pose        # mocap pose (config: pose_source external)
    ros2 launch vtol_tracking px4.launch.py config:=px4_thrust_torque.yaml sim:=true duration:=20

Arguments
  config        params file or a bare name in share/vtol_tracking/config
                (default: px4_thrust_torque.yaml; px4_attitude.yaml for output_mode attitude)
  namespace     ROS namespace of the vehicle's nodes (default: none). PX4's topics keep their
                absolute names (px4.* parameters; with UXRCE_DDS_NS_IDX, set them per vehicle)
  pose_topic    remap the controller's pose, for a mocap pose (default: pose, the bridge's)
  trajectory    true: also run the trajectory generator (default: true)
  sim           true: the simulator stands in for PX4 (its autopilot.* section of the config),
                everything on simulated time, lockstep unless mode:=realtime (default: false)
  mode          with sim: lockstep | realtime (default: the config's)
  duration      with sim: simulated seconds, then the launch ends (default: 0 = until Ctrl-C)
  controller_cpus  the controller's cpu_affinity, a taskset list ('1', '0,2') (default: '')
On a vehicle everything runs on the wall clock (use_sim_time false): the bridge stamps PX4's
messages with it in us, which PX4's uXRCE-DDS timesync (UXRCE_DDS_SYNCT) maps to its own time.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration

from launch import LaunchDescription
from vtol_tracking.launch_support import bridge_nodes


def _nodes(context):
    return bridge_nodes(context, LaunchConfiguration, 'px4_bridge')


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'config', default_value='px4_thrust_torque.yaml', description='params file'
            ),
            DeclareLaunchArgument('namespace', default_value='', description='ROS namespace'),
            DeclareLaunchArgument(
                'pose_topic', default_value='pose', description="the controller's pose source"
            ),
            DeclareLaunchArgument('imu_topic', default_value='imu', description='gyro source'),
            DeclareLaunchArgument(
                'trajectory', default_value='true', description='also run trajectory_generator'
            ),
            DeclareLaunchArgument(
                'sim', default_value='false', description='the simulator stands in for PX4'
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
