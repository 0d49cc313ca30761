"""The controller's computation without ROS (vtol_tracking/ros/pipeline.py), which the node and
`vtol-tracking replay` share."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import load_scenario, parameters_from_yaml
from vtol_tracking.core import frames
from vtol_tracking.core.baselines import DifferentiatedGeometric
from vtol_tracking.core.controller import VelocityFreeController
from vtol_tracking.errors import ParameterError
from vtol_tracking.ros import params
from vtol_tracking.ros.pipeline import build_control
from vtol_tracking.ros.sync import ACCEL, JERK, POSE, SNAP

PAPER = Path(__file__).resolve().parents[2] / 'config' / 'paper.yaml'
MS = 1_000_000


def _values(**over) -> dict:
    flat = parameters_from_yaml(PAPER, 'controller')
    flat.update(over)
    return params.check_values(params.CONTROLLER, flat, trajectory='optional')[1]


def test_the_pipeline_steps_the_law_on_the_samples_of_each_stamp():
    """Ten lockstep steps from message values (REP-103) equal the law stepped by hand on the
    same samples in the paper's frames, with the config's limits."""
    scen = load_scenario(PAPER)
    traj = scen.make_trajectory()
    ctl = build_control(_values())
    assert ctl.lockstep and not ctl.internal and isinstance(ctl.sup.law, VelocityFreeController)
    law = VelocityFreeController(scen.gains, scen.vehicle)
    handlers = {s: ctl.reference_handler(s) for s in (POSE, ACCEL, JERK, SNAP)}
    ctl.activate(0.0)
    pose = (-2.0, -5.0, 1.0, 0.0, 0.0, math.sin(0.05), math.cos(0.05))
    gyro = (0.1, -0.2, 0.05)
    for k in range(10):
        ns = 2 * k * MS
        r = traj.sample(ns * 1e-9)
        assert not ctl.ready(ns)
        handlers[POSE](ns, (*r.p, 0.0, 0.0, 0.0, 1.0))
        handlers[ACCEL](ns, tuple(r.a))
        handlers[JERK](ns, tuple(r.j))
        assert not ctl.ready(ns)  # the reference sample is complete, the gyro is not there
        handlers[SNAP](ns, tuple(r.s))
        assert ctl.imu_sample(ns, gyro, ns * 1e-9) and ctl.ready(ns)
        cmd = ctl.step(ns, ctl.pose_input(pose, 'world'), ns * 1e-9)
        out = law.step(
            ns * 1e-9,
            frames.vec_ros_to_paper(pose[:3]),
            frames.quat_ros_to_paper(pose[3:]),
            frames.vec_ros_to_paper(gyro),
            frames.reference_ros_to_paper(r),
        )
        T, tau, _ = scen.supervisor.limits.saturate(out.thrust, out.tau)
        assert cmd.mode == 'TRACKING' and ctl.last_ns == ns
        assert cmd.thrust == pytest.approx(T, rel=1e-12)
        assert cmd.tau == pytest.approx(tuple(tau), rel=1e-9, abs=1e-12)
        vals = ctl.wrench_values(cmd)
        assert vals[:3] == (0.0, 0.0, cmd.thrust)
        assert vals[3:] == pytest.approx(tuple(frames.vec_paper_to_ros(np.array(cmd.tau))))
    # a non-finite gyro sample is refused and counted; a repeated stamp is not new
    assert not ctl.imu_sample(20 * MS, (math.nan, 0.0, 0.0), 0.02)
    assert not ctl.imu_sample(18 * MS, gyro, 0.018)
    assert ctl.sup.counts['rejected_imu'] == 1


def test_the_parameters_choose_the_law_and_the_reference():
    ctl = build_control(_values(controller_type='geometric', reference_source='internal'))
    assert isinstance(ctl.sup.law, DifferentiatedGeometric) and ctl.internal
    assert ctl.clock_ref is not None and not ctl.ready(123)
    ctl.imu_sample(123, (0.0, 0.0, 0.0), 0.0)
    assert ctl.ready(123)  # the gyro only: no reference topics to wait for
    # the internal reference starts on the next control-grid stamp after the clock given
    late = build_control(_values(reference_source='internal'), reference_start_ns=3 * MS)
    assert late.clock_ref.shift == pytest.approx(0.004)
    assert build_control(_values(mode='realtime')).lockstep is False


def test_bad_parameters_name_the_parameter():
    with pytest.raises(ParameterError, match="'limits.max_thrust'"):
        build_control(_values(**{'limits.max_thrust': -1.0}))
    values = {k: v for k, v in _values().items() if not k.startswith('trajectory.')}
    assert any('no trajectory' in w for w in build_control(values).warnings)
    with pytest.raises(ParameterError, match="'reference_source'.*trajectory"):
        build_control(dict(values, reference_source='internal'))
