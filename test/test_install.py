"""The ROS install path: colcon build, then the executables under install/<pkg>/lib/<pkg>/."""

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

EXECUTABLES = ('vtol-tracking', 'trajectory_generator', 'controller', 'simulator', 'recorder')


def installed_env(install: Path) -> dict:
    """What `source install/local_setup.sh` sets, for a subprocess."""
    out = subprocess.run(
        ['bash', '-c', f'. "{install}/local_setup.sh" && env -0'], capture_output=True, check=True
    )
    env = dict(line.split('=', 1) for line in out.stdout.decode().split('\0') if '=' in line)
    assert str(install / 'vtol_tracking') in env.get('AMENT_PREFIX_PATH', '')
    return env


def test_colcon_installs_executables_config_launch_and_the_ament_marker(colcon_install):
    pkg = colcon_install / 'vtol_tracking'
    for exe in EXECUTABLES:
        assert os.access(pkg / 'lib' / 'vtol_tracking' / exe, os.X_OK), exe
    share = pkg / 'share' / 'vtol_tracking'
    assert (share / 'package.xml').exists() and (share / 'config' / 'paper.yaml').exists()
    assert (share / 'config' / 'fastdds_profile.xml').exists(), (
        'the Fast DDS profile of sim.launch.py'
    )
    assert (
        pkg / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'vtol_tracking'
    ).exists()
    assert list((share / 'launch').glob('*.launch.py')), 'launch files must be installed to share/'
    for layout in ('rviz/vtol_tracking.rviz', 'foxglove/vtol_tracking.json'):
        assert (share / 'config' / layout).exists(), f'{layout}: the README opens it from share/'
    assert (share / 'config' / 'plotjuggler' / 'vtol_tracking.xml').exists()
    include = Path(sysconfig.get_paths()['include'])
    if shutil.which('cc') and (include / 'Python.h').is_file():
        # the compiled law: optional, but built wherever a compiler and the headers are
        assert list(pkg.glob('lib/python3*/site-packages/vtol_tracking/core/_claw*.so'))


def test_installed_cli_runs_from_the_install_space_and_finds_its_config_by_name(
    colcon_install, tmp_path
):
    env = installed_env(colcon_install)
    exe = colcon_install / 'vtol_tracking' / 'lib' / 'vtol_tracking' / 'vtol-tracking'
    p = subprocess.run(
        [str(exe), 'check-gains', 'paper'], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert p.returncode == 0, p.stderr
    assert 'certificate: valid' in p.stdout
    where = subprocess.run(
        [sys.executable, '-c', 'import vtol_tracking; print(vtol_tracking.__file__)'],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert str(colcon_install) in where, 'the installed copy must shadow the source tree'
