"""px4.launch.py and mavros.launch.py, checked without a ROS 2 launch install (the recording
stubs of test_launch_files.py): which nodes, remaps, parameters and clocks they give."""

from __future__ import annotations

from .test_launch_files import CONFIG, _load, _nodes, _run


def _mod(name, monkeypatch):
    mod = _load(name, monkeypatch)
    import vtol_tracking.launch_support as ls

    monkeypatch.setattr(ls, 'resolve_config', lambda v: str(CONFIG / v))
    return mod


def test_px4_launch_on_a_vehicle(monkeypatch):
    mod = _mod('px4.launch.py', monkeypatch)
    defaults, actions = _run(mod, namespace='uav1')
    assert defaults['config'] == 'px4_thrust_torque.yaml' and defaults['sim'] == 'false'
    nodes = _nodes(actions)
    assert set(nodes) == {'controller', 'px4_bridge', 'trajectory_generator'}
    for n in nodes.values():
        assert n['namespace'] == 'uav1' and n['parameters'][0] == str(
            CONFIG / 'px4_thrust_torque.yaml'
        )
        assert n['parameters'][1] == {'use_sim_time': False}  # the wall clock: PX4's timesync
        assert n['remappings'] == []  # pose and imu come from the bridge


def test_px4_launch_with_a_mocap_pose(monkeypatch):
    mod = _mod('px4.launch.py', monkeypatch)
    _, actions = _run(mod, pose_topic='/vrpn_mocap/uav1/pose', trajectory='false')
    nodes = _nodes(actions)
    assert set(nodes) == {'controller', 'px4_bridge'}
    assert nodes['controller']['remappings'] == [('pose', '/vrpn_mocap/uav1/pose')]


def test_px4_launch_in_simulation(monkeypatch):
    mod = _mod('px4.launch.py', monkeypatch)
    _, actions = _run(mod, sim='true', mode='lockstep', duration='12', namespace='uav2')
    nodes = _nodes(actions)
    assert set(nodes) == {'controller', 'px4_bridge', 'trajectory_generator', 'simulator'}
    assert nodes['px4_bridge']['parameters'][1]['setpoint_timestamp'] == 'command'
    assert nodes['simulator']['parameters'][1]['stop_time'] == 12.0
    for n in nodes.values():
        assert n['parameters'][1]['use_sim_time'] is True and n['parameters'][1]['mode'] == (
            'lockstep'
        )
        assert ('/clock', '/uav2/clock') in n['remappings']
    handlers = [a for a in actions if type(a).__name__ == 'RegisterEventHandler']
    assert handlers and handlers[0].args[0].kwargs['target_action'].kwargs['executable'] == (
        'simulator'
    )


def test_mavros_launch_remaps_the_controller_to_mavros(monkeypatch):
    mod = _mod('mavros.launch.py', monkeypatch)
    defaults, actions = _run(mod)
    assert defaults['config'] == 'mavros.yaml'
    nodes = _nodes(actions)
    assert set(nodes) == {'controller', 'mavros_bridge', 'trajectory_generator'}
    assert set(nodes['controller']['remappings']) == {
        ('pose', '/mavros/local_position/pose'),
        ('imu', '/mavros/imu/data'),
    }
    assert 'setpoint_timestamp' not in nodes['mavros_bridge']['parameters'][1]
    _, actions = _run(mod, sim='true')
    nodes = _nodes(actions)
    assert 'simulator' in nodes and nodes['controller']['remappings'] == []
