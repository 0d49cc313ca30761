"""Simulation: trajectory_generator, controller and simulator (and optionally the recorder).

    ros2 launch vtol_tracking sim.launch.py config:=paper.yaml namespace:=uav1 record:=true

Arguments
  config     params file: a path, or a bare name (``paper``, ``figure_eight.yaml``) looked up in
             the package's share/vtol_tracking/config (default: paper.yaml)
  namespace  ROS namespace of the vehicle (default: none). With a namespace, /clock is remapped
             to /<namespace>/clock so several simulated vehicles keep their own time.
  mode       lockstep | realtime (default: the config's, lockstep when it has none)
  duration   simulated seconds; the simulator stops there and the launch shuts down
             (default: 0 = run until Ctrl-C)
  record     true: also start the recorder (MCAP bag)          (default: false)
  bag        the recorder's output directory (default: the recorder's own default)
  executor   events | single (default: the config's / the nodes' default, events)
Every node runs with use_sim_time: true; the simulator owns /clock. Unless
FASTRTPS_DEFAULT_PROFILES_FILE is set, the nodes get the package's Fast DDS profile
(config/fastdds_profile.xml: 100 ms heartbeats, so a lost sample of a 500 Hz stream is resent
at once).
"""

from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
    TimerAction,
)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from vtol_tracking.launch_support import PACKAGE, resolve_config, truthy
from vtol_tracking.ros.dds import profile_env


def _nodes(context):
    config = resolve_config(LaunchConfiguration('config').perform(context))
    ns = LaunchConfiguration('namespace').perform(context).strip('/')
    mode = LaunchConfiguration('mode').perform(context).strip()
    duration = float(LaunchConfiguration('duration').perform(context) or 0.0)
    executor = LaunchConfiguration('executor').perform(context).strip()
    record = truthy(LaunchConfiguration('record').perform(context))
    bag = LaunchConfiguration('bag').perform(context).strip()

    common = {'use_sim_time': True}
    if executor:
        common['executor'] = executor
    remaps = [('/clock', f'/{ns}/clock')] if ns else []
    env = profile_env()  # config/fastdds_profile.xml, unless the user chose a profile

    def node(executable, extra=None):
        params = [config, dict(common, **(extra or {}))]
        return Node(
            package=PACKAGE,
            executable=executable,
            name=executable,
            namespace=ns or None,
            parameters=params,
            remappings=remaps,
            output='screen',
            emulate_tty=True,
            sigterm_timeout='5',
            additional_env=env or None,
        )

    mode_params = {'mode': mode} if mode else {}
    sim_params = dict(mode_params, **({'stop_time': duration} if duration > 0 else {}))
    actions = [
        LogInfo(msg=f'vtol_tracking: {config}, namespace {"/" + ns if ns else "/"}'),
        node('trajectory_generator'),
        node('controller', mode_params),
    ]
    if record:
        actions.append(node('recorder', {'output': bag} if bag else None))
        # the simulator starts the plant once the recorder listens too (it subscribes pose and
        # imu when it sees the simulator's publishers, with the QoS they offer)
        sim_params.setdefault('wait_for', 'cmd/wrench=2,pose=2,imu=2,ground_truth/odom=1')
    simulator = node('simulator', sim_params)
    actions.append(simulator)
    # when the simulator is done (stop_time reached, or a failure), end the launch; a recorder
    # first gets 2 s to take what is still on its way (the publishers must live meanwhile)
    on_exit = [EmitEvent(event=Shutdown(reason='the simulator has stopped'))]
    if record:
        on_exit = [TimerAction(period=2.0, actions=on_exit)]
    actions.append(RegisterEventHandler(OnProcessExit(target_action=simulator, on_exit=on_exit)))
    return actions


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'config',
                default_value='paper.yaml',
                description='params file, or a bare name in share/vtol_tracking/config',
            ),
            DeclareLaunchArgument(
                'namespace', default_value='', description='ROS namespace of the vehicle'
            ),
            DeclareLaunchArgument(
                'mode', default_value='', description="lockstep | realtime ('' = the config's)"
            ),
            DeclareLaunchArgument(
                'duration', default_value='0', description='simulated seconds; 0 = until Ctrl-C'
            ),
            DeclareLaunchArgument(
                'record', default_value='false', description='also start the recorder'
            ),
            DeclareLaunchArgument(
                'bag', default_value='', description="recorder output directory ('' = its default)"
            ),
            DeclareLaunchArgument(
                'executor', default_value='', description="events | single ('' = default)"
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
