"""The controller (and the trajectory generator) on a real vehicle: no simulator, wall-clock time.

    ros2 launch vtol_tracking controller.launch.py config:=mocap.yaml namespace:=uav1 \
        pose_topic:=/vrpn_mocap/uav1/pose imu_topic:=/mavros/imu/data

Arguments
  config          params file or a bare name in share/vtol_tracking/config (default: mocap.yaml)
  namespace       ROS namespace (default: none)
  pose_topic      remap the controller's `pose` (PoseStamped, REP-103 world/body) (default: pose)
  imu_topic       remap the controller's `imu` (sensor_msgs/Imu, body FLU) (default: imu)
  wrench_topic    remap `cmd/wrench` (WrenchStamped, body FLU) (default: cmd/wrench)
  trajectory      true: also run the trajectory generator (default: true)
  use_sim_time    (default: false)
  controller_cpus the controller's cpu_affinity, a taskset list ('1', '0,2'): all its threads
                  on those cores (default: '', the config's; README, "Flying a real vehicle")
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from vtol_tracking.launch_support import PACKAGE, cpu_affinity, resolve_config, truthy
from vtol_tracking.ros import topics

#: launch argument -> the controller's topic (the table's entry) it remaps; default: the same
_REMAPS = (
    ('pose_topic', topics.POSE),
    ('imu_topic', topics.IMU),
    ('wrench_topic', topics.CMD_WRENCH),
)


def _nodes(context):
    config = resolve_config(LaunchConfiguration('config').perform(context))
    ns = LaunchConfiguration('namespace').perform(context).strip('/') or None
    sim_time = truthy(LaunchConfiguration('use_sim_time').perform(context))
    remaps = []
    for arg, topic in _REMAPS:
        target = LaunchConfiguration(arg).perform(context).strip()
        if target and target != topic.name:
            remaps.append((topic.name, target))
    params = [config, {'use_sim_time': sim_time}]
    pin = cpu_affinity(LaunchConfiguration('controller_cpus').perform(context))
    actions = [
        Node(
            package=PACKAGE,
            executable='controller',
            name='controller',
            namespace=ns,
            parameters=[config, {'use_sim_time': sim_time, **pin}],
            remappings=remaps,
            output='screen',
            emulate_tty=True,
        )
    ]
    if truthy(LaunchConfiguration('trajectory').perform(context)):
        actions.append(
            Node(
                package=PACKAGE,
                executable='trajectory_generator',
                name='trajectory_generator',
                namespace=ns,
                parameters=params,
                output='screen',
                emulate_tty=True,
            )
        )
    return actions


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'config', default_value='mocap.yaml', description='params file or bare name'
            ),
            DeclareLaunchArgument('namespace', default_value='', description='ROS namespace'),
            *(
                DeclareLaunchArgument(
                    arg,
                    default_value=topic.name,
                    description=f"remap the controller's {topic.name} ({topic.msgtype})",
                )
                for arg, topic in _REMAPS
            ),
            DeclareLaunchArgument(
                'trajectory', default_value='true', description='also run trajectory_generator'
            ),
            DeclareLaunchArgument('use_sim_time', default_value='false', description='use /clock'),
            DeclareLaunchArgument(
                'controller_cpus',
                default_value='',
                description="the controller's cpu_affinity (a taskset list), e.g. '1'",
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
