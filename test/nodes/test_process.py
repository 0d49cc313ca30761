"""A node process starts OpenBLAS with one thread, unless its environment says otherwise."""

import os
import subprocess
import sys

# the threads of a process that has imported a node module (rclpy starts none before init)
COUNT = (
    "import os, vtol_tracking.nodes.controller, numpy; print(len(os.listdir('/proc/self/task')))"
)


def _threads(**env) -> int:
    e = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}
    e.update(env)
    out = subprocess.run([sys.executable, '-c', COUNT], env=e, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return int(out.stdout.split()[-1])


def test_a_node_process_runs_openblas_on_one_thread_unless_told_otherwise():
    default, one = _threads(), _threads(OPENBLAS_NUM_THREADS='1')
    assert default == one  # the package's default: one thread
    if len(os.sched_getaffinity(0)) >= 2:  # OpenBLAS caps its pool at the CPUs it may use
        assert _threads(OPENBLAS_NUM_THREADS='2') == one + 1  # the user's value is kept
