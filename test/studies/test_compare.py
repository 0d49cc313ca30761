"""`vtol-tracking compare` at tiny sizes: the sampled-data limit, noise amplification, outputs."""

import json
import math
from pathlib import Path

import pytest

from vtol_tracking.studies import cli
from vtol_tracking.studies import compare as cp

REPO = Path(__file__).resolve().parents[2]
CONFIGS = [str(REPO / 'config' / 'paper.yaml'), str(REPO / 'config' / 'hover.yaml')]


@pytest.fixture(scope='module')
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp('compare')
    argv = [
        'compare',
        '--config',
        *CONFIGS,
        '--noise',
        '0,5/0',
        '--rates',
        '200,500',
        '--duration',
        '1',
        '--window',
        '0.4',
        '--plant-rate',
        '500',
        '--mc-runs',
        '2',
        '--mc-duration',
        '0.6',
        '--mc-hold',
        '0.2',
        '--workers',
        '1',  # in this process: no worker interpreters to start (test_montecarlo runs two)
        '--quiet',
        '--out',
        str(out),
    ]
    assert cli.main(argv) == 0
    return json.loads((out / 'compare.json').read_text()), out


def pick(res, **kw):
    sel = [r for r in res['runs'] if all(r[k] == v for k, v in kw.items())]
    assert sel, kw
    return sel


def test_table1_gains_diverge_at_200_hz_and_the_retuned_set_does_not(result):
    res, _ = result
    for r in pick(res, gains='table1', rate_hz=200.0):
        # the geometric baselines share the velocity-free attitude linearization: same limit
        assert r['status'] == 'diverged' and r['diverged_at_s'] < 0.2, r
    for r in pick(res, gains='table1', controller='velocity-free', rate_hz=200.0):
        assert r['certificate_valid'] is False
    for r in pick(res, gains='retuned', rate_hz=200.0):
        assert r['status'] != 'diverged', r
    for r in pick(res, gains='retuned', controller='velocity-free'):
        assert r['certificate_valid'] is True
    for r in pick(res, gains='table1', rate_hz=500.0):
        assert r['status'] != 'diverged', r


def test_differentiated_velocity_amplifies_position_noise_into_torque(result):
    # what 5 mm of position noise adds to the torque RMS at 500 Hz (Table 1 gains, hover)
    res, _ = result

    def added(controller):
        rows = {
            r['noise']: r
            for r in pick(
                res, gains='table1', controller=controller, rate_hz=500.0, scenario='hover'
            )
        }
        return rows['5 mm / 0 deg']['rms_torque_Nm'] - rows['none']['rms_torque_Nm']

    diff, full, vf = added('differentiated'), added('full-state'), added('velocity-free')
    assert diff > 1.0  # N m: the finite-differenced velocity tilts b3d
    assert diff > 20.0 * abs(full) and diff > 20.0 * abs(vf)


def test_outputs_table_and_figures(result):
    res, out = result
    assert len(res['runs']) == 2 * 2 * 2 * 3 * 2  # scenarios x noise x rates x controllers x sets
    assert [(m['gains'], m['controller']) for m in res['montecarlo']] == [
        (g, c) for g in cp.GAIN_SETS for c in ('velocity-free', 'full-state', 'differentiated')
    ]
    table = (out / 'table.md').read_text()
    assert '**diverged**' in table and '### Monte Carlo set' in table
    assert 'velocity-free (retuned)' in table
    header = (out / 'compare.csv').read_text().splitlines()[0].split(',')
    assert header == list(cp.CSV_COLUMNS)
    assert res['gains']['retuned']['velocity_free']['k_q'] == cp.RETUNED['k_q']
    assert 'bandwidth' in res['gains']['how']
    for name in (
        'compare_rms_error.png',
        'compare_settle_time.png',
        'compare_peak_thrust.png',
        'compare_peak_torque.png',
        'compare_torque_rms.png',
        'compare_failures.png',
    ):
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n', name


def test_noise_and_rate_lists_parse_and_bad_ones_are_named():
    assert cp.parse_noise('0, 5/1') == ((0.0, 0.0), (0.005, math.radians(1.0)))
    assert cp.parse_rates('100,1000') == (100.0, 1000.0)
    for bad in ('x', '-1/0', ''):
        with pytest.raises(ValueError, match='--noise'):
            cp.parse_noise(bad)
    with pytest.raises(ValueError, match='--rates'):
        cp.parse_rates('0,100')
    with pytest.raises(ValueError, match='--gains'):
        cp.CompareOptions(gain_sets=('best',))
