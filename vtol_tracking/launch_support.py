"""What the launch files share (plain Python: launch and launch_ros stay in the launch files).

Imported by launch/sim.launch.py and launch/controller.launch.py on a Jazzy install.
"""

from __future__ import annotations

from .config import parse_cpu_list
from .config import resolve_config as _resolve

PACKAGE = 'vtol_tracking'


def resolve_config(value: str) -> str:
    """:func:`vtol_tracking.config.resolve_config` as the str a launch file passes on."""
    return str(_resolve(value))


def truthy(value: str) -> bool:
    """A launch argument read as a boolean ('true', '1', 'yes', 'on')."""
    return value.strip().lower() in ('1', 'true', 'yes', 'on')


def cpu_affinity(cpus: str) -> dict:
    """The controller's parameter override for launch argument ``controller_cpus`` (a taskset
    list: '1', '0,2', '2-3'): ``{'cpu_affinity': cpus}``, or {} for '' (the config's value
    stands). Raises ValueError naming the argument for anything else."""
    cpus = cpus.strip()
    parse_cpu_list(cpus, 'controller_cpus')
    return {'cpu_affinity': cpus} if cpus else {}


def bridge_nodes(context, LaunchConfiguration, bridge: str) -> list:
    """The actions of px4.launch.py / mavros.launch.py (launch and launch_ros are imported
    here, at launch time): controller (+ trajectory_generator) + ``bridge``, and with
    ``sim:=true`` the simulator standing in for the autopilot, on simulated time.

    ``LaunchConfiguration`` is the launch file's (so the launch files stay the only place that
    imports launch). The controller is remapped to pose_topic / imu_topic unless sim is true (the
    simulator then publishes pose and imu itself, or px4_bridge does).
    """
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.event_handlers import OnProcessExit
    from launch.events import Shutdown
    from launch_ros.actions import Node

    from .ros.dds import profile_env

    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context).strip()

    config = resolve_config(arg('config'))
    ns = arg('namespace').strip('/') or None
    sim = truthy(arg('sim'))
    common = {'use_sim_time': sim}
    mode = arg('mode')
    if sim and mode:
        common['mode'] = mode
    # in simulation a setpoint carries its pose's stamp: exact in lockstep, harmless in realtime
    bridge_extra = {'setpoint_timestamp': 'command'} if sim and bridge == 'px4_bridge' else {}
    remaps = []
    if not sim:
        for name, topic in (('pose_topic', 'pose'), ('imu_topic', 'imu')):
            target = arg(name)
            if target and target != topic:
                remaps.append((topic, target))
    clock = [('/clock', f'/{ns}/clock')] if (sim and ns) else []
    env = profile_env() if sim else None

    def node(executable, extra=None, remappings=()):
        return Node(
            package=PACKAGE,
            executable=executable,
            name=executable,
            namespace=ns,
            parameters=[config, dict(common, **(extra or {}))],
            remappings=list(remappings) + clock,
            output='screen',
            emulate_tty=True,
            additional_env=env or None,
        )

    pin = cpu_affinity(arg('controller_cpus'))
    actions = [node('controller', pin, remappings=remaps), node(bridge, bridge_extra)]
    if truthy(arg('trajectory')):
        actions.append(node('trajectory_generator'))
    if sim:
        duration = float(arg('duration') or 0.0)
        extra = {'stop_time': duration} if duration > 0 else {}
        simulator = node('simulator', extra)
        actions.append(simulator)
        actions.append(
            RegisterEventHandler(
                OnProcessExit(
                    target_action=simulator,
                    on_exit=[EmitEvent(event=Shutdown(reason='the simulator has stopped'))],
                )
            )
        )
    return actions
