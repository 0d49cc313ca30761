"""Node parameters: bad files refuse to start (naming the parameter); gains change at run time
only when the certificate stays valid; unsafe parameters are read only."""

from __future__ import annotations

import subprocess

import pytest

from vtol_tracking.launcher import node_command, start_node, stop_processes

from .harness import CONFIG, Collector, derived_config


def _bad_config(tmp_path, edit) -> str:
    return str(derived_config('paper.yaml', tmp_path / 'bad.yaml', edit))


def _set(key, value):
    def edit(p):
        d = p
        *head, last = key.split('.')
        for h in head:
            d = d.setdefault(h, {})
        d[last] = value

    return edit


def _drop(key):
    def edit(p):
        d = p
        *head, last = key.split('.')
        for h in head:
            d = d[h]
        del d[last]

    return edit


BAD = [
    ('controller', _set('gains.k_p', -1.0), 'gains.k_p'),
    ('controller', _set('gains.k_pp', 1.0), 'gains.k_pp'),
    ('controller', _set('vehicle.inertia', [0.1, 0.1]), 'vehicle.inertia'),
    ('controller', _set('control_rate', 0.0), 'control_rate'),
    ('controller', _set('gains.k_omega', 60.0), 'gains'),  # certificate: sampling broken at 500 Hz
    ('controller', _set('mode', 'turbo'), 'mode'),
    ('trajectory_generator', _set('trajectory.type', 'spiral'), 'trajectory.type'),
    ('trajectory_generator', _set('trajectory.radius', [1.0, 2.0, 3.0]), 'trajectory.radius'),
    ('trajectory_generator', _set('trajectory.wobble', 1.0), 'trajectory.wobble'),
    ('trajectory_generator', _drop('trajectory.type'), 'trajectory.type'),
    ('trajectory_generator', _set('reference_rate', -5.0), 'reference_rate'),
    ('simulator', _set('plant.mass', 0.0), 'plant.mass'),
    ('simulator', _set('initial.position', 'up'), 'initial.position'),
    ('simulator', _set('imu_rate', 300.0), 'imu_rate'),  # lockstep needs n x control_rate
    ('simulator', _set('plant.max_torque', [1.0, -1.0, 1.0]), 'plant.max_torque'),
    ('controller', _set('limits.max_thrust', -1.0), 'limits.max_thrust'),
    ('controller', _set('limits.min_thrust', 80.0), 'limits.min_thrust'),  # above max_thrust
    ('controller', _set('failsafe.action', 'drop'), 'failsafe.action'),
    ('controller', _set('failsafe.pose_timeout', 0.0), 'failsafe.pose_timeout'),
    ('controller', _set('checks.max_dt', 60.0), 'checks.max_dt'),
    ('controller', _set('checks.quaternion_slack', 0.1), 'checks.quaternion_slack'),
    ('controller', _set('angular_velocity_source', 'gps'), 'angular_velocity_source'),
    ('controller', _set('controller_type', 'pid'), 'controller_type'),
    ('controller', _set('reference_source', 'radio'), 'reference_source'),
    ('simulator', _set('faults.pose_dropout_probability', 1.5), 'faults.pose_dropout_probability'),
    ('simulator', _set('faults.gyro_bias', [0.1]), 'faults.gyro_bias'),
]


NODE_CLASSES = {
    'controller': ('vtol_tracking.nodes.controller', 'ControllerNode'),
    'simulator': ('vtol_tracking.nodes.simulator', 'SimulatorNode'),
    'trajectory_generator': (
        'vtol_tracking.nodes.trajectory_generator',
        'TrajectoryGeneratorNode',
    ),
}


@pytest.mark.parametrize('node,edit,name', BAD, ids=[f'{n}-{k}' for n, _, k in BAD])
def test_a_bad_parameter_file_is_refused_naming_the_parameter(
    node, edit, name, in_process_ros, tmp_path
):
    """The node's own start-up path (parameters, configs, certificate), run in this process:
    the ParameterError names the parameter. (The exit code 2 of the process is the next test.)"""
    import importlib

    import rclpy

    from vtol_tracking.errors import ParameterError

    cfg = _bad_config(tmp_path, edit)
    mod, cls = NODE_CLASSES[node]
    node_cls = getattr(importlib.import_module(mod), cls)
    ctx_args = ['--ros-args', '--params-file', cfg]
    rclpy.init(args=ctx_args)
    try:
        with pytest.raises((ParameterError, ValueError)) as err:
            n = node_cls()
            try:
                n.start()
            finally:
                n.destroy_node()
        text = str(err.value)
        assert f"'{name}" in text or f'{name}:' in text, text
    finally:
        rclpy.try_shutdown()


@pytest.mark.parametrize(
    'node,edit,name',
    [BAD[0], BAD[4], BAD[6], BAD[11]],
    ids=['controller', 'certificate', 'trajectory_generator', 'simulator'],
)
def test_a_bad_parameter_file_exits_2_with_one_line_naming_it(node, edit, name, ros_env, tmp_path):
    cfg = _bad_config(tmp_path, edit)
    p = subprocess.run(
        node_command(node, cfg), env=ros_env, capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert f"'{name}" in p.stderr or f'{name}:' in p.stderr, p.stderr
    assert 'Traceback' not in p.stderr, p.stderr


@pytest.mark.parametrize('node', ['controller', 'simulator', 'trajectory_generator'])
def test_a_malformed_yaml_file_refuses_to_start(node, ros_env, tmp_path):
    bad = tmp_path / 'broken.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    gains: {k_p: [1, 2\n')
    p = subprocess.run(
        node_command(node, bad), env=ros_env, capture_output=True, text=True, timeout=60
    )
    assert p.returncode == 2 and 'Traceback' not in p.stderr, (p.returncode, p.stderr)
    assert 'broken.yaml' in p.stderr and 'cannot be parsed' in p.stderr, p.stderr


def test_without_require_certificate_an_invalid_certificate_only_warns(
    ros_env, in_process_ros, tmp_path
):
    cfg = _bad_config(tmp_path, _set('gains.k_omega', 60.0))  # sampling broken at 500 Hz
    argv = node_command('controller', cfg, params={'require_certificate': False})
    proc = start_node('controller', argv, ros_env, tmp_path)
    try:
        c = Collector(topics=('controller/status',))
        try:
            assert c.spin_until(lambda: c.status().get('certificate_valid') == 'false', 30.0), (
                proc.log_tail()
            )
            assert proc.poll() is None  # running, not refused
        finally:
            c.close()
    finally:
        codes = stop_processes({'controller': proc})
    assert codes['controller'] == 0
    assert 'the gain certificate is not valid' in proc.log_text()


def test_integer_values_are_accepted_for_doubles(ros_env, tmp_path):
    """YAML `mass: 3` is a ROS integer; the nodes take it for 3.0 (as the offline path does)."""
    cfg = _bad_config(tmp_path, _set('plant.mass', 3))
    argv = node_command('simulator', cfg, params={'start_timeout': 0.5})
    p = subprocess.run(argv, env=ros_env, capture_output=True, text=True, timeout=60)
    # no controller: it stops after start_timeout with code 3 - after accepting every parameter
    assert p.returncode == 3, p.stderr
    assert 'no controller after start_timeout' in p.stderr


def _threads_once_logged(proc, word: str) -> list:
    """The thread ids of a running node process once its log names ``word`` (within 60 s)."""
    import os
    import time

    end = time.monotonic() + 60.0
    while word not in proc.log_text() and proc.poll() is None:
        assert time.monotonic() < end, proc.log_tail()
        time.sleep(0.1)
    assert proc.poll() is None, proc.log_tail()
    return [int(t) for t in os.listdir(f'/proc/{proc.pid}/task')]


def test_realtime_priority_runs_the_controllers_threads_on_sched_fifo(
    ros_env, tmp_path, fifo_allowed
):
    """realtime_priority: every thread of the controller on SCHED_FIFO at that priority where
    the machine allows it; elsewhere one warning saying what to allow, and the node runs."""
    import os

    argv = node_command('controller', CONFIG / 'paper.yaml', params={'realtime_priority': 5})
    proc = start_node('controller', argv, ros_env, tmp_path)
    try:
        tids = _threads_once_logged(proc, 'realtime_priority')
        policies = {os.sched_getscheduler(t) for t in tids}
        if fifo_allowed(5):
            assert 'every thread at SCHED_FIFO 5' in proc.log_text()
            assert len(tids) > 1 and policies == {os.SCHED_FIFO}  # DDS's threads too
            assert {os.sched_getparam(t).sched_priority for t in tids} == {5}
        else:
            assert 'CAP_SYS_NICE' in proc.log_text() and policies == {os.SCHED_OTHER}
    finally:
        codes = stop_processes({'controller': proc})
    assert codes['controller'] == 0, proc.log_tail()


def test_cpu_affinity_pins_every_thread_of_the_controller(ros_env, tmp_path):
    """cpu_affinity: every thread of the controller (rclpy's and the DDS's) on those CPUs,
    said once in the log; a list that is no CPU list exits 2 naming the parameter."""
    import os
    import subprocess

    cpu = max(os.sched_getaffinity(0))
    argv = node_command('controller', CONFIG / 'paper.yaml', params={'cpu_affinity': str(cpu)})
    proc = start_node('controller', argv, ros_env, tmp_path)
    try:
        tids = _threads_once_logged(proc, 'cpu_affinity')
        assert f'cpu_affinity: every thread on CPU {cpu}' in proc.log_text()
        assert len(tids) > 1 and all(os.sched_getaffinity(t) == {cpu} for t in tids)
    finally:
        codes = stop_processes({'controller': proc})
    assert codes['controller'] == 0, proc.log_tail()
    bad = node_command('controller', CONFIG / 'paper.yaml', params={'cpu_affinity': '1;2'})
    p = subprocess.run(bad, env=ros_env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert "parameter 'cpu_affinity': '1;2' is not a CPU list" in p.stderr


def _param_client(node, fqn):
    from rcl_interfaces.srv import GetParameters, SetParameters

    return (
        node.create_client(SetParameters, f'{fqn}/set_parameters'),
        node.create_client(GetParameters, f'{fqn}/get_parameters'),
    )


def _call(collector, client, request):
    return collector.call(client, request)  # every request here is idempotent


def test_gain_changes_are_checked_against_the_certificate(ros_env, in_process_ros, tmp_path):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    proc = start_node(
        'controller', node_command('controller', CONFIG / 'paper.yaml'), ros_env, tmp_path
    )
    c = Collector(topics=())
    try:
        set_client, get_client = _param_client(c.node, '/controller')

        def set_params(**kv):
            req = SetParameters.Request(
                parameters=[
                    Parameter(k.replace('__', '.'), value=v).to_parameter_msg()
                    for k, v in kv.items()
                ]
            )
            return [(r.successful, r.reason) for r in _call(c, set_client, req).results]

        ok, reason = set_params(gains__k_beta=10.0)[0]  # k_q k_beta = 400 < (36)'s bound
        assert not ok and 'certificate' in reason and 'condition36' in reason, reason
        ok, reason = set_params(gains__k_omega=60.0)[0]  # attitude loop too fast for 500 Hz
        assert not ok and 'sampling' in reason, reason
        ok, reason = set_params(gains__k_p=-1.0)[0]
        assert not ok and 'gains.k_p' in reason, reason
        ok, reason = set_params(gains__k_p=0.35)[0]
        assert ok, reason
        ok, reason = set_params(vehicle__mass=2.0)[0]  # unsafe in flight: read only
        assert not ok and 'read-only' in reason.lower().replace(' ', '-'), reason
        ok, reason = set_params(diagnostics_decimation=10)[0]
        assert ok, reason
        from rcl_interfaces.srv import GetParameters

        res = _call(c, get_client, GetParameters.Request(names=['gains.k_p', 'gains.k_beta']))
        assert [v.double_value for v in res.values] == [0.35, 40.0]
    finally:
        c.close()
        codes = stop_processes({'controller': proc})
    assert codes['controller'] == 0, proc.log_tail()
    assert 'gains changed: gains.k_p=0.35' in proc.log_text()


def test_every_parameter_has_a_descriptor_with_description_and_ranges(
    ros_env, in_process_ros, tmp_path
):
    from rcl_interfaces.srv import DescribeParameters, ListParameters

    proc = start_node(
        'trajectory_generator',
        node_command('trajectory_generator', CONFIG / 'paper.yaml'),
        ros_env,
        tmp_path,
    )
    proc2 = start_node(
        'simulator',
        node_command('simulator', CONFIG / 'paper.yaml', params={'start_timeout': 0.0}),
        ros_env,
        tmp_path,
    )
    c = Collector(topics=())
    try:
        for fqn, must in (
            (
                '/trajectory_generator',
                {
                    'trajectory.type',
                    'trajectory.radius',
                    'reference_rate',
                    'lookahead',
                    'trajectory.start_time',
                },
            ),
            ('/simulator', {'plant.mass', 'initial.position', 'mode', 'wrench_timeout'}),
        ):
            lst = c.node.create_client(ListParameters, f'{fqn}/list_parameters')
            names = _call(c, lst, ListParameters.Request()).result.names
            assert must <= set(names), (fqn, sorted(names))
            desc = c.node.create_client(DescribeParameters, f'{fqn}/describe_parameters')
            ours = [
                n for n in names if n not in ('use_sim_time', 'start_type_description_service')
            ]
            ds = _call(c, desc, DescribeParameters.Request(names=ours)).descriptors
            for d in ds:
                assert d.description, d.name
            by = {d.name: d for d in ds}
            if fqn == '/simulator':
                assert by['plant.mass'].read_only and by['plant.mass'].floating_point_range
                assert by['plant.mass'].floating_point_range[0].from_value == pytest.approx(1e-3)
                assert 'one of' in by['mode'].additional_constraints
            else:
                assert (
                    by['trajectory.type'].read_only
                    and 'helix' in by['trajectory.type'].additional_constraints
                )
    finally:
        c.close()
        codes = stop_processes({'t': proc, 's': proc2})
    assert codes['t'] == 0, proc.log_tail()
    # start_timeout = 0 waits for a controller for ever (no EXIT_TIMEOUT = 3): the simulator is
    # still waiting when SIGINT ends it, which exits 0
    assert codes['s'] == 0, proc2.log_tail()
