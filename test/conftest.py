"""Shared fixtures. ROS tests get a DDS domain of their own and localhost-only discovery."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: In CI (CI=true) every dependency must be there: a skip is a failure (see the hooks below).
IN_CI = bool(os.environ.get('CI'))
CI_SKIP = 'skipped in CI, where every dependency must be present'
# The suite starts about 140 node processes: they fork from one preloaded interpreter per
# worker (vtol_tracking.launcher.forkserver) instead of each importing rclpy and numpy anew.
# VTOL_TRACKING_SPAWN=exec runs the suite with exec'd nodes, as ros2 run starts them.
os.environ.setdefault('VTOL_TRACKING_SPAWN', 'fork')


def _skip_reason(report) -> str:
    lr = report.longrepr
    return lr[2] if isinstance(lr, tuple) and len(lr) == 3 else str(lr)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """In CI, a skipped test fails: a missing colcon, rclpy, scipy or mcap-ros2-support must
    not pass silently."""
    outcome = yield
    rep = outcome.get_result()
    if IN_CI and rep.skipped and not hasattr(rep, 'wasxfail'):
        rep.outcome = 'failed'
        rep.longrepr = f'{CI_SKIP}: {_skip_reason(rep)}'


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """The same for a whole module skipped at import (``pytest.importorskip``)."""
    outcome = yield
    rep = outcome.get_result()
    if IN_CI and rep.skipped:
        rep.outcome = 'failed'
        rep.longrepr = f'{CI_SKIP}: {_skip_reason(rep)}'


@pytest.fixture
def ros_domain():
    """A reserved ROS_DOMAIN_ID; yields the lease (``lease.env()`` gives an isolated environ,
    with the Fast DDS profile `vtol-tracking sim` uses)."""
    from vtol_tracking.ros.domain import reserve_domain

    with reserve_domain() as lease:
        yield lease


@pytest.fixture
def ros_env(ros_domain):
    """os.environ isolated to a private domain and localhost; for subprocesses."""
    return ros_domain.env()


@pytest.fixture
def in_process_ros(ros_domain, monkeypatch):
    """Isolate this test process itself (for tests that call rclpy.init here)."""
    for k, v in ros_domain.env().items():
        if k.startswith('ROS_') or k.startswith('FASTRTPS_'):
            monkeypatch.setenv(k, v)
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    return ros_domain


@pytest.fixture(scope='session')
def colcon_install(tmp_path_factory):
    """Build the package with colcon once per session (once for all pytest-xdist workers: they
    share the base temp dir's parent, and a lock file serializes the build); returns the install
    space Path."""
    import fcntl

    if shutil.which('colcon') is None and not (Path(sys.executable).parent / 'colcon').exists():
        pytest.skip('colcon is not installed (make test installs colcon-core and colcon-ros)')
    colcon = shutil.which('colcon') or str(Path(sys.executable).parent / 'colcon')
    # this run's own temp dir: under pytest-xdist each worker's basetemp is a child of it
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get('PYTEST_XDIST_WORKER') else base
    with open(shared / 'colcon.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = shared / 'colcon' / 'install'
        if not (shared / 'colcon' / '.built').exists():
            if (shared / 'colcon').exists():
                shutil.rmtree(shared / 'colcon')
            (shared / 'colcon').mkdir()
            _colcon_build(colcon, shared / 'colcon')
            (shared / 'colcon' / '.built').touch()
        return done


def _colcon_build(colcon: str, work: Path) -> None:
    src = work / 'src'
    src.mkdir()
    # colcon wants a source tree: copy only what the package installs.
    dst = src / 'vtol_tracking'
    shutil.copytree(
        REPO,
        dst,
        ignore=shutil.ignore_patterns(
            '.venv',
            'build',
            'install',
            'log',
            '.git',
            'bags',
            '__pycache__',
            '*.egg-info',
            '.pytest_cache',
        ),
    )
    env = dict(os.environ)
    env.setdefault('COLCON_HOME', str(work / '.colcon'))
    proc = subprocess.run(
        [
            colcon,
            'build',
            '--base-paths',
            str(src),
            '--build-base',
            str(work / 'build'),
            '--install-base',
            str(work / 'install'),
            '--event-handlers',
            'console_direct-',
        ],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if proc.returncode != 0:
        raise RuntimeError(f'colcon build failed:\n{proc.stdout}\n{proc.stderr}')


# --- closed loops on the wall clock ------------------------------------------------------------
WALLCLOCK = 'wallclock'


def pytest_configure(config):
    config.addinivalue_line(
        'markers',
        f'{WALLCLOCK}: a closed loop on the wall clock (mode realtime with a plant); it runs '
        'last and alone, while no other test of the run holds the machine',
    )


def pytest_collection_modifyitems(config, items):
    """The wall-clock loops go last (a stable sort: every xdist worker gets the same order), so
    that waiting for the machine (below) costs the other worker no more than its last tests."""
    items.sort(key=lambda item: item.get_closest_marker(WALLCLOCK) is not None)


@pytest.fixture(autouse=True)
def _machine_share(request, tmp_path_factory):
    """Every test holds the run's machine lock shared; a ``wallclock`` test holds it alone. A
    realtime loop answers late when another test's processes take its core, and how late is
    the machine's business, not the code's; alone it holds its assertions on one core beside
    two CPU hogs."""
    import fcntl

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get('PYTEST_XDIST_WORKER') else base
    alone = request.node.get_closest_marker(WALLCLOCK) is not None
    with open(shared / 'machine.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX if alone else fcntl.LOCK_SH)
        yield


@pytest.fixture
def fifo_allowed():
    """fifo_allowed(priority) -> whether this machine lets a process of ours run SCHED_FIFO at
    that priority (root or CAP_SYS_NICE, or an rtprio limit): tried on a child of its own."""

    def allowed(priority: int) -> bool:
        p = subprocess.Popen(['sleep', '30'])
        try:
            os.sched_setscheduler(p.pid, os.SCHED_FIFO, os.sched_param(priority))
            return True
        except PermissionError:
            return False
        finally:
            p.kill()
            p.wait()

    return allowed
