"""The paper's reproduction (Section 5, Table 1), the frame symmetry, and sampled global
convergence."""

from pathlib import Path

import numpy as np
import pytest

from vtol_tracking.config import InitialState, Scenario, load_scenario
from vtol_tracking.core.gains import lambda_bound
from vtol_tracking.core.metrics import norms
from vtol_tracking.core.simulate import simulate, summarize

REPO = Path(__file__).resolve().parents[2]
PAPER = REPO / 'config' / 'paper.yaml'


@pytest.fixture(scope='module')
def paper_trace():
    return simulate(load_scenario(PAPER), duration=40.0, control_rate=1000.0, plant_rate=1000.0)


def test_paper_initial_error_is_the_papers(paper_trace):
    # derivation §7: e(0) = (2.161, -1.755, -1) in the paper frame
    np.testing.assert_allclose(paper_trace.e[0] * [1, -1, -1], (2.161, -1.755, -1.0), atol=1e-3)


def test_paper_scenario_converges_by_40_s(paper_trace):
    i = paper_trace.at(40.0)
    assert norms(paper_trace.e)[i] < 1e-3
    assert norms(paper_trace.ev)[i] < 1e-3
    assert norms(paper_trace.qe)[i] < 1e-4
    assert norms(paper_trace.vhat - paper_trace.v)[i] < 1e-3


def test_paper_thrust_stays_below_the_a_priori_bound_lambda(paper_trace):
    scen = load_scenario(PAPER)
    delta_d = float(np.max(norms(scen.make_trajectory().sample_many(paper_trace.t)['a'])))
    assert np.max(paper_trace.thrust) < lambda_bound(scen.gains, scen.vehicle, delta_d)
    assert np.min(paper_trace.thrust) > 0.0


def test_paper_to_ros_map_is_an_exact_symmetry():
    ros = load_scenario(PAPER)
    paper = Scenario(
        name='paper-frame',
        vehicle=ros.vehicle,
        plant=ros.plant,
        gains=ros.gains,
        trajectory={
            'type': 'helix',
            'center': [0.0, 0.0, 0.0],
            'radius': [10.0, 10.0],
            'omega': [0.1, 0.1],
            'phase': [2.0, 2.4],
            'climb_rate': 1.0,
        },
        initial=InitialState(position=(-2.0, 5.0, -1.0)),
        supervisor=ros.supervisor,  # the same limits: per-axis clipping commutes with D
    )
    a = simulate(ros, duration=10.0, control_rate=500.0)
    b = simulate(
        paper, duration=10.0, control_rate=500.0, input_frame='paper', output_frame='paper'
    )
    for key in ('e', 'ev', 'qe', 'tau', 'omega'):
        np.testing.assert_allclose(
            norms(getattr(a, key)), norms(getattr(b, key)), rtol=1e-9, atol=1e-12
        )
    np.testing.assert_allclose(a.thrust, b.thrust, rtol=1e-12)
    # and the trace of the paper-frame run, mapped to ROS, is the ROS run
    np.testing.assert_allclose(a.e, b.e * [1, -1, -1], atol=1e-9)


def test_500hz_stays_within_one_percent_of_1khz_and_200hz_diverges(paper_trace):
    scen = load_scenario(PAPER)
    t500 = simulate(scen, duration=10.0, control_rate=500.0, plant_rate=1000.0)
    for t in (2.0, 5.0, 10.0):
        a, b = norms(t500.e)[t500.at(t)], norms(paper_trace.e)[paper_trace.at(t)]
        assert abs(a - b) <= 0.01 * b
    # the law alone (no limits): derivation §6, the sampled loop blows up at t ~ 0.085 s
    t200 = simulate(scen, duration=1.0, control_rate=200.0, plant_rate=1000.0, supervisor=False)
    assert t200.diverged_at is not None and t200.diverged_at < 0.5


def test_at_200hz_the_torque_limits_turn_the_divergence_into_a_yaw_limit_cycle():
    """With paper.yaml's limits the unstable yaw mode saturates instead of blowing up; the
    supervisor's measured-rate check flags it (the node goes to HOLD with require_certificate)."""
    scen = load_scenario(PAPER)
    tr = simulate(scen, duration=2.0, control_rate=200.0, plant_rate=1000.0)
    assert tr.diverged_at is None and tr.supervisor['rate_check'] == 'ERROR'
    yaw = tr.tau[tr.t > 1.0, 2]
    lim = scen.supervisor.limits.max_torque[2]
    assert np.mean(np.abs(yaw) >= lim - 1e-9) > 0.5  # at the limit most of the time
    assert np.any(yaw > 0) and np.any(yaw < 0)


def test_summary_reports_settle_time_final_errors_and_peaks(paper_trace):
    s = summarize(paper_trace, settle_tol=0.05)
    assert 5.0 < s['settle_time_s'] < 40.0
    assert s['final_e_m'] < 1e-3 and s['peak_thrust_N'] > 29.4 and s['saturated_steps'] == 0


def test_csv_has_the_documented_columns(tmp_path):
    # a 1 s run: the columns are the point, and formatting the 40 s trace cost a second
    paper_trace = simulate(load_scenario(PAPER), duration=1.0)
    out = tmp_path / 'run.csv'
    paper_trace.to_csv(out)
    header = out.read_text().splitlines()[0].split(',')
    for col in (
        't',
        'e_x',
        'e_y',
        'e_z',
        'ev_x',
        'ev_y',
        'ev_z',
        'qe_x',
        'qe_y',
        'qe_z',
        'thrust',
        'tau_x',
        'tau_y',
        'tau_z',
        'vhat_x',
        'vhat_y',
        'vhat_z',
    ):
        assert col in header
    data = np.loadtxt(out, delimiter=',', skiprows=1)
    assert data.shape == (len(paper_trace.t), len(header))
    np.testing.assert_allclose(
        data[:, header.index('e_y')], paper_trace.e[:, 1], rtol=1e-8, atol=1e-9
    )
