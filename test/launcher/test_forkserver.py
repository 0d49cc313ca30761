"""Nodes forked from the preloaded server are node processes as start_node would exec them:
their own argv, environment, log, signals and exit code; a server that goes takes its children
with it; what the server cannot serve is exec'd."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from vtol_tracking.launcher import forkserver
from vtol_tracking.launcher.processes import _module_args, node_command, start_node, stop_processes
from vtol_tracking.ros.private import PrivateNode

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def _fork_env(env: dict, **extra) -> dict:
    return {**env, forkserver.SPAWN_ENV: 'fork', **extra}


def _gone(pid: int, timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def test_the_spawn_mode_comes_from_the_environment_and_a_typo_is_named():
    assert forkserver.spawn_mode({}) == 'exec'
    assert forkserver.spawn_mode({forkserver.SPAWN_ENV: ' Fork '}) == 'fork'
    with pytest.raises(ValueError, match='VTOL_TRACKING_SPAWN.*forked'):
        forkserver.spawn_mode({forkserver.SPAWN_ENV: 'forked'})


def test_only_what_a_process_reads_at_start_up_decides_compatibility():
    env = {
        'PYTHONPATH': '/a',
        'PYTHONUNBUFFERED': '1',
        'LD_LIBRARY_PATH': '/b',
        'OPENBLAS_NUM_THREADS': '1',
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
        'ROS_DOMAIN_ID': '7',
        'RCUTILS_CONSOLE_OUTPUT_FORMAT': '{message}',
    }
    assert forkserver.startup_environment(env) == {
        'PYTHONPATH': '/a',
        'LD_LIBRARY_PATH': '/b',
        'OPENBLAS_NUM_THREADS': '1',
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
    }


def test_a_forked_node_gets_its_own_argv_environment_and_log(ros_env, in_process_ros, tmp_path):
    """Two forked generators: each in the graph under the namespace its argv names (so also in
    the test's domain, from its environment), each logging in the format its own environment
    sets, to its own file; SIGINT stops both with exit code 0."""
    procs = {}
    for tag in ('a', 'b'):
        env = _fork_env(
            ros_env, RCUTILS_CONSOLE_OUTPUT_FORMAT=f'FORMAT-{tag} {{name}}: {{message}}'
        )
        argv = node_command('trajectory_generator', CONFIG / 'paper.yaml', f'/fs_{tag}')
        procs[tag] = start_node('trajectory_generator', argv, env, tmp_path, f'{tag}.')
    probe = PrivateNode('fork_probe')
    try:
        assert all(isinstance(p.popen, forkserver.ForkedProcess) for p in procs.values())
        assert len({p.pid for p in procs.values()} | {os.getpid()}) == 3

        def both_in_graph():
            names = set(probe.node.get_node_names_and_namespaces())
            return {('trajectory_generator', '/fs_a'), ('trajectory_generator', '/fs_b')} <= names

        end = time.monotonic() + 60
        while not both_in_graph() and time.monotonic() < end:
            probe.executor.spin_once(timeout_sec=0.05)
        assert both_in_graph()
        for tag, p in procs.items():
            end = time.monotonic() + 30
            while 'FORMAT-' not in p.log_text() and time.monotonic() < end:
                time.sleep(0.05)
            other = 'b' if tag == 'a' else 'a'
            assert f'FORMAT-{tag} ' in p.log_text()
            assert f'FORMAT-{other} ' not in p.log_text()
    finally:
        probe.close()
        rcs = stop_processes(procs)
    assert rcs == {'a': 0, 'b': 0}


def test_a_bad_parameter_exit_code_and_a_kill_signal_come_back_as_from_popen(ros_env, tmp_path):
    env = _fork_env(ros_env)
    bad = node_command('controller', CONFIG / 'paper.yaml', params={'control_rate': -5.0})
    p = start_node('controller', bad, env, tmp_path, 'bad.')
    assert isinstance(p.popen, forkserver.ForkedProcess)
    assert p.popen.wait(timeout=60) == 2
    assert 'control_rate' in p.log_text()

    p = start_node('controller', node_command('controller', CONFIG / 'paper.yaml'), env, tmp_path)
    with pytest.raises(subprocess.TimeoutExpired):
        p.popen.wait(timeout=0.2)
    assert p.poll() is None
    p.popen.kill()
    assert p.popen.wait(timeout=30) == -signal.SIGKILL
    p.popen.send_signal(signal.SIGTERM)  # after the exit: nothing is signalled


def test_another_startup_environment_gets_a_server_of_its_own(ros_env, tmp_path):
    """A bridge vehicle's nodes carry the vendored messages' paths: what the interpreter reads at
    start-up differs, so they fork from another server, and the usual ones still fork from
    theirs, whichever came first."""
    argv = node_command('controller', CONFIG / 'paper.yaml', params={'control_rate': -5.0})
    procs = []
    for i, extra in enumerate(({'PYTHONPATH': str(tmp_path)}, {}, {'PYTHONPATH': str(tmp_path)})):
        procs.append(
            start_node('controller', argv, _fork_env(ros_env, **extra), tmp_path, f'{i}.')
        )
    assert all(isinstance(p.popen, forkserver.ForkedProcess) for p in procs)
    servers = [p.popen._server for p in procs]
    assert servers[0] is servers[2] and servers[0] is not servers[1]
    assert [p.popen.wait(timeout=60) for p in procs] == [2, 2, 2]


def test_what_no_server_serves_is_execd(ros_env, tmp_path):
    """Exec mode, a node the server has not imported (a bridge) and an installed console script
    start with Popen."""
    argv = node_command('controller', CONFIG / 'paper.yaml', params={'control_rate': -5.0})
    cases = [
        ('controller', argv, {**ros_env, forkserver.SPAWN_ENV: 'exec'}),
        ('px4_bridge', node_command('px4_bridge', None), _fork_env(ros_env)),
        ('controller', ['/bin/false', '--ros-args'], _fork_env(ros_env)),
    ]
    for i, (name, argv, env) in enumerate(cases):
        p = start_node(name, argv, env, tmp_path, f'{i}.')
        try:
            assert isinstance(p.popen, subprocess.Popen), (name, argv[:4])
        finally:
            stop_processes([p])


def test_the_children_get_sigterm_when_their_server_goes(ros_env, tmp_path):
    env = _fork_env(ros_env)
    server = forkserver.ForkServer(env)
    try:
        args = _module_args('controller', node_command('controller', CONFIG / 'paper.yaml'))
        module = 'vtol_tracking.nodes.controller'
        child = server.spawn(module, args, env, str(tmp_path), tmp_path / 'c.log')
        assert child.poll() is None
    finally:
        server.close()  # its stdin closes: it sends SIGTERM to its children and exits
    assert _gone(child.pid)
    assert child.wait(timeout=5) in (0, -signal.SIGTERM)
