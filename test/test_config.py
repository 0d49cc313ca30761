"""One YAML for every consumer: the ROS params layout, typed configs, errors that name
the parameter."""

from pathlib import Path

import pytest
import yaml

from vtol_tracking.config import (
    PARAMETERS,
    load_scenario,
    parameters_from_yaml,
    parse_cpu_list,
    scenario_from_parameters,
)
from vtol_tracking.core import frames

REPO = Path(__file__).resolve().parents[1]
CONFIGS = sorted((REPO / 'config').glob('*.yaml'))


def test_paper_yaml_is_table1_in_ros_frames():
    s = load_scenario(REPO / 'config' / 'paper.yaml')
    g = s.gains
    assert (
        g.k_p,
        g.k_d,
        g.lam,
        g.k_theta1,
        g.k_theta2,
        g.k_beta,
        g.k_q,
        g.k_Omega,
        g.L_p,
        g.L_v,
    ) == (0.3, 0.5, 1.0, 1.5, 1.5, 40.0, 40.0, 30.0, 1.5, 0.8)
    assert (s.vehicle.mass, s.vehicle.inertia, s.vehicle.gravity) == (3.0, (0.13, 0.13, 0.04), 9.8)
    # p(0) = (-2, 5, -1) in the paper frame
    assert tuple(frames.vec_ros_to_paper(s.initial.position)) == (-2.0, 5.0, -1.0)
    assert s.initial.plant_state().p == (-2.0, 5.0, -1.0)
    ref = frames.reference_ros_to_paper(s.make_trajectory().sample(3.0))
    import math

    assert ref.p.tolist() == pytest.approx(
        [10 * math.cos(0.3 + 2), 10 * math.sin(0.3 + 2.4), 3.0], abs=1e-12
    )


@pytest.mark.parametrize('path', CONFIGS, ids=[p.name for p in CONFIGS])
def test_every_shipped_config_uses_the_ros_params_layout_and_loads(path):
    doc = yaml.safe_load(path.read_text())
    assert 'ros__parameters' in doc['/**']
    flat = parameters_from_yaml(path)
    if 'trajectory.type' in flat:
        load_scenario(path)


def test_parameters_table_describes_every_entry_with_a_unit_or_a_name():
    names = [p.name for p in PARAMETERS]
    assert len(names) == len(set(names))
    for p in PARAMETERS:
        assert p.description
        if p.min is not None:
            vals = p.default if isinstance(p.default, list) else [p.default]
            assert all(p.min <= v <= p.max for v in vals), p.name


@pytest.mark.parametrize(
    'key,value,needle',
    [
        ('gains.k_q', -1.0, 'gains.k_q'),
        ('gains.k_bogus', 1.0, 'gains.k_bogus'),
        ('vehicle.inertia', [0.1, 0.1], 'vehicle.inertia'),
        ('control_rate', 0.0, 'control_rate'),
        ('trajectory.type', 'spiral', 'trajectory'),
        ('initial.orientation', [0.0, 0.0, 0.0, 0.0], 'initial.orientation'),
        ('plant.max_thrust', -5.0, 'plant.max_thrust'),
    ],
)
def test_bad_values_are_rejected_naming_the_parameter(key, value, needle):
    flat = parameters_from_yaml(REPO / 'config' / 'paper.yaml')
    flat[key] = value
    with pytest.raises(ValueError, match=needle.replace('.', r'\.')):
        scen = scenario_from_parameters(flat)
        scen.initial.plant_state()


def test_plant_defaults_to_the_controller_model_when_absent():
    flat = {
        k: v
        for k, v in parameters_from_yaml(REPO / 'config' / 'paper.yaml').items()
        if not k.startswith('plant.')
    }
    flat['vehicle.mass'] = 2.5
    assert scenario_from_parameters(flat).plant.mass == 2.5


def test_file_errors_say_which_file_and_what_is_wrong(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gains: {k_p: 1}\n')
    with pytest.raises(ValueError, match='ros__parameters'):
        load_scenario(bad)
    with pytest.raises(FileNotFoundError, match='does not exist'):
        load_scenario(tmp_path / 'missing.yaml')


def test_a_cpu_list_reads_as_taskset_reads_it():
    assert parse_cpu_list('') == () and parse_cpu_list('  ') == ()
    assert parse_cpu_list('1') == (1,)
    assert parse_cpu_list('3,0-1, 5') == (0, 1, 3, 5)
    assert parse_cpu_list('2-2,2') == (2,)
    for bad in ('a', '1;2', '-1', '1,', '2-1', '1 2', '1.5'):
        with pytest.raises(ValueError, match="cpu_affinity: .*e.g. '1'"):
            parse_cpu_list(bad)
