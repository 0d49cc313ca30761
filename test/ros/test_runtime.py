"""ros/runtime: the warning throttle on per-message paths."""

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
