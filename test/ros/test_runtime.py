"""ros/runtime: the warning throttle on per-message paths, and the scheduling parameters
(realtime_priority, cpu_affinity) reaching every thread of a process."""

import pytest

from vtol_tracking.ros.runtime import Throttle


def test_a_throttle_passes_once_per_period_of_its_clock():
    now = [100.0]
    gate = Throttle(1.0, clock=lambda: now[0])
    seen = []
    for t in (100.0, 100.2, 100.99, 101.0, 101.5, 103.7, 103.8):
        now[0] = t
        seen.append(gate())
    assert seen == [True, False, False, True, False, True, False]


def test_a_throttle_first_passes_whatever_the_clock_reads():
    assert Throttle(10.0, clock=lambda: -1e9)()
    assert Throttle(10.0, clock=lambda: 0.0)()


@pytest.fixture
def four_threads():
    """(pid, thread ids) of a child process running four threads: a call that sets something
    per thread must reach each one, not only the first."""
    import os
    import subprocess
    import sys

    child = subprocess.Popen(
        [
            sys.executable,
            '-c',
            'import threading, time\n'
            'for _ in range(3):\n'
            '    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()\n'
            'print(flush=True); time.sleep(30)',
        ],
        stdout=subprocess.PIPE,
    )
    try:
        child.stdout.readline()  # its threads run
        tids = [int(t) for t in os.listdir(f'/proc/{child.pid}/task')]
        assert len(tids) == 4
        yield child.pid, tids
    finally:
        child.kill()
        child.wait()


def test_realtime_priority_puts_every_thread_on_sched_fifo_or_says_why_not(
    fifo_allowed, four_threads
):
    import os

    from vtol_tracking.ros.runtime import set_realtime_priority

    pid, tids = four_threads
    assert set_realtime_priority(0, pid) is None
    assert {os.sched_getscheduler(t) for t in tids} == {os.SCHED_OTHER}
    why = set_realtime_priority(7, pid)
    if fifo_allowed(7):
        assert why is None
        assert {os.sched_getscheduler(t) for t in tids} == {os.SCHED_FIFO}
        assert {os.sched_getparam(t).sched_priority for t in tids} == {7}
    else:
        assert 'CAP_SYS_NICE' in why and 'ulimit -r' in why
        assert {os.sched_getscheduler(t) for t in tids} == {os.SCHED_OTHER}


def test_a_thread_refused_leaves_every_thread_on_the_normal_scheduler(monkeypatch):
    import os
    import threading

    from vtol_tracking.ros import runtime

    stop = threading.Event()
    extra = [threading.Thread(target=stop.wait, daemon=True) for _ in range(2)]
    for t in extra:
        t.start()
    tids = sorted(int(t) for t in os.listdir(f'/proc/{os.getpid()}/task'))
    assert len(tids) >= 3
    policy = dict.fromkeys(tids, os.SCHED_OTHER)
    refused = tids[-1]  # the last: the others are moved first

    def fake(tid, pol, _param):
        if tid == refused and pol == os.SCHED_FIFO:
            raise PermissionError(1, 'Operation not permitted')
        policy[tid] = pol

    monkeypatch.setattr(runtime.os, 'sched_setscheduler', fake)
    why = runtime.set_realtime_priority(20)
    assert 'refused (Operation not permitted)' in why
    assert set(policy.values()) == {os.SCHED_OTHER}  # the ones moved before it are moved back
    stop.set()


def test_cpu_affinity_pins_every_thread_or_says_why_not(four_threads):
    import os

    from vtol_tracking.ros.runtime import set_cpu_affinity

    pid, tids = four_threads
    offered = sorted(os.sched_getaffinity(0))
    assert set_cpu_affinity((), pid) is None
    assert all(os.sched_getaffinity(t) == set(offered) for t in tids)
    assert set_cpu_affinity([offered[-1]], pid) is None
    assert all(os.sched_getaffinity(t) == {offered[-1]} for t in tids)  # each, not the first
    why = set_cpu_affinity([max(offered) + 1000], pid)
    assert f'CPU {max(offered) + 1000} not available' in why
    assert all(os.sched_getaffinity(t) == {offered[-1]} for t in tids)  # nothing changed
