"""The launch files, checked without a ROS 2 launch install: `launch` and `launch_ros` are
replaced by recording stubs, then generate_launch_description() and its OpaqueFunction run."""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

LAUNCH = Path(__file__).resolve().parents[2] / 'launch'
CONFIG = Path(__file__).resolve().parents[2] / 'config'


class _Action:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]


def _stub_modules(monkeypatch):
    launch = types.ModuleType('launch')
    launch.LaunchDescription = type('LaunchDescription', (_Action,), {})
    actions = types.ModuleType('launch.actions')
    for n in (
        'DeclareLaunchArgument',
        'EmitEvent',
        'LogInfo',
        'OpaqueFunction',
        'RegisterEventHandler',
        'TimerAction',
    ):
        setattr(actions, n, type(n, (_Action,), {}))
    handlers = types.ModuleType('launch.event_handlers')
    handlers.OnProcessExit = type('OnProcessExit', (_Action,), {})
    events = types.ModuleType('launch.events')
    events.Shutdown = type('Shutdown', (_Action,), {})
    subs = types.ModuleType('launch.substitutions')
    subs.LaunchConfiguration = _LaunchConfiguration
    launch_ros = types.ModuleType('launch_ros')
    ros_actions = types.ModuleType('launch_ros.actions')
    ros_actions.Node = type('Node', (_Action,), {})
    for name, mod in (
        ('launch', launch),
        ('launch.actions', actions),
        ('launch.event_handlers', handlers),
        ('launch.events', events),
        ('launch.substitutions', subs),
        ('launch_ros', launch_ros),
        ('launch_ros.actions', ros_actions),
    ):
        monkeypatch.setitem(sys.modules, name, mod)


def _load(name, monkeypatch):
    _stub_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location(name.replace('.', '_'), LAUNCH / name)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run(mod, **overrides):
    ld = mod.generate_launch_description()
    entities = ld.args[0]
    defaults = {
        e.args[0]: e.kwargs['default_value']
        for e in entities
        if type(e).__name__ == 'DeclareLaunchArgument'
    }
    for e in entities:
        if type(e).__name__ == 'DeclareLaunchArgument':
            assert e.kwargs.get('description'), e.args[0]
    ctx = types.SimpleNamespace(launch_configurations={**defaults, **overrides})
    fn = [e for e in entities if type(e).__name__ == 'OpaqueFunction'][0].kwargs['function']
    return defaults, fn(ctx)


def _nodes(actions):
    return {a.kwargs['executable']: a.kwargs for a in actions if type(a).__name__ == 'Node'}


def test_sim_launch(monkeypatch):
    for v in (
        'FASTRTPS_DEFAULT_PROFILES_FILE',
        'FASTDDS_DEFAULT_PROFILES_FILE',
        'RMW_IMPLEMENTATION',
    ):
        monkeypatch.delenv(v, raising=False)
    mod = _load('sim.launch.py', monkeypatch)
    monkeypatch.setattr(
        mod, 'resolve_config', lambda v: str(CONFIG / (v if v.endswith('.yaml') else v + '.yaml'))
    )
    defaults, actions = _run(
        mod, config='paper', namespace='uav1', record='true', duration='12', mode='lockstep'
    )
    assert defaults['config'] == 'paper.yaml' and defaults['record'] == 'false'
    nodes = _nodes(actions)
    assert set(nodes) == {'trajectory_generator', 'controller', 'simulator', 'recorder'}
    for n in nodes.values():  # the package's Fast DDS profile, as `vtol-tracking sim` uses
        assert (
            Path(n['additional_env']['FASTRTPS_DEFAULT_PROFILES_FILE']).name
            == 'fastdds_profile.xml'
        )
    for n in nodes.values():
        assert n['package'] == 'vtol_tracking' and n['namespace'] == 'uav1'
        assert (
            n['parameters'][0] == str(CONFIG / 'paper.yaml')
            and n['parameters'][1]['use_sim_time'] is True
        )
        assert ('/clock', '/uav1/clock') in n['remappings']
    assert nodes['simulator']['parameters'][1]['stop_time'] == 12.0
    assert nodes['controller']['parameters'][1]['mode'] == 'lockstep'
    assert (
        'pose=2' in nodes['simulator']['parameters'][1]['wait_for']
    )  # the recorder listens first
    handlers = [a for a in actions if type(a).__name__ == 'RegisterEventHandler']
    assert handlers and type(handlers[0].args[0]).__name__ == 'OnProcessExit'
    on_exit = handlers[0].args[0].kwargs['on_exit']
    assert type(on_exit[0]).__name__ == 'TimerAction'  # the recorder drains before the end
    _, actions = _run(mod, config='paper')
    nodes = _nodes(actions)
    handlers = [a for a in actions if type(a).__name__ == 'RegisterEventHandler']
    assert type(handlers[0].args[0].kwargs['on_exit'][0]).__name__ == 'EmitEvent'
    assert 'recorder' not in nodes and nodes['simulator']['namespace'] is None
    assert nodes['simulator']['remappings'] == []


def test_sim_launch_resolves_bare_config_names_in_the_share(monkeypatch, tmp_path):
    mod = _load('sim.launch.py', monkeypatch)
    share = tmp_path / 'share' / 'vtol_tracking'
    (share / 'config').mkdir(parents=True)
    (share / 'config' / 'hover.yaml').write_text('/**: {ros__parameters: {}}\n')
    ament = types.ModuleType('ament_index_python.packages')
    ament.get_package_share_directory = lambda pkg: str(share)
    monkeypatch.setitem(sys.modules, 'ament_index_python.packages', ament)
    assert mod.resolve_config('hover') == str(share / 'config' / 'hover.yaml')
    assert mod.resolve_config('hover.yaml') == str(share / 'config' / 'hover.yaml')
    with pytest.raises(FileNotFoundError, match="config 'nope' is neither a file nor one of"):
        mod.resolve_config('nope')


def test_controller_launch_remaps_the_real_sources(monkeypatch):
    mod = _load('controller.launch.py', monkeypatch)
    monkeypatch.setattr(mod, 'resolve_config', lambda v: str(CONFIG / v))
    defaults, actions = _run(
        mod, pose_topic='/vrpn_mocap/uav1/pose', imu_topic='/mavros/imu/data', namespace='uav1'
    )
    assert defaults['config'] == 'mocap.yaml'
    nodes = _nodes(actions)
    assert set(nodes) == {'controller', 'trajectory_generator'}
    c = nodes['controller']
    assert ('pose', '/vrpn_mocap/uav1/pose') in c['remappings'] and (
        'imu',
        '/mavros/imu/data',
    ) in c['remappings']
    assert c['parameters'][1] == {'use_sim_time': False}


def test_controller_cpus_sets_only_the_controllers_cpu_affinity(monkeypatch):
    """controller_cpus:=1 gives the controller the parameter cpu_affinity '1' over the config's;
    the generator keeps its own, and the default overrides nothing."""
    mod = _load('controller.launch.py', monkeypatch)
    monkeypatch.setattr(mod, 'resolve_config', lambda v: str(CONFIG / v))
    defaults, actions = _run(mod, controller_cpus=' 1 ')
    assert defaults['controller_cpus'] == ''
    nodes = _nodes(actions)
    assert nodes['controller']['parameters'][1] == {'use_sim_time': False, 'cpu_affinity': '1'}
    assert all('cpu_affinity' not in p for p in nodes['trajectory_generator']['parameters'][1:])
    _, actions = _run(mod)
    assert _nodes(actions)['controller']['parameters'][1] == {'use_sim_time': False}


@pytest.mark.parametrize('name', ['px4.launch.py', 'mavros.launch.py'])
def test_the_bridge_launches_pin_the_controller_too(monkeypatch, name):
    import vtol_tracking.launch_support as support

    mod = _load(name, monkeypatch)
    monkeypatch.setattr(support, 'resolve_config', lambda v: str(CONFIG / v))
    _, actions = _run(mod, controller_cpus='0,2-3')
    nodes = _nodes(actions)
    assert nodes['controller']['parameters'][1]['cpu_affinity'] == '0,2-3'
    others = [n for e, n in nodes.items() if e != 'controller']
    assert others and all('cpu_affinity' not in n['parameters'][1] for n in others)


@pytest.mark.parametrize('value', ['one', '1;rm -rf /', '-1', '1,', '1 2', '3-2'])
def test_a_controller_cpus_that_is_no_cpu_list_is_refused_naming_the_argument(value):
    from vtol_tracking.launch_support import cpu_affinity

    with pytest.raises(ValueError, match=r"controller_cpus: .* e\.g\. '1'"):
        cpu_affinity(value)
