"""Parameter tables, validation and descriptors: one source of truth for all nodes."""

from __future__ import annotations

from pathlib import Path

import pytest

from vtol_tracking.config import PARAMETERS, parameters_from_yaml
from vtol_tracking.core.trajectory import TRAJECTORY_TYPES, parameter_specs
from vtol_tracking.ros import params
from vtol_tracking.ros.params import ParameterError, check_values

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def test_every_shared_parameter_is_declared_by_the_nodes_the_table_says():
    for spec in PARAMETERS:
        for node in spec.nodes:
            assert spec in params.specs_for(node)
    names = {s.name for s in params.specs_for('controller')}
    assert {'gains.k_p', 'vehicle.mass', 'mode', 'sync_timeout', 'diagnostics_decimation'} <= names
    assert not any(n.startswith('plant.') for n in names)
    sim = {s.name for s in params.specs_for('simulator')}
    assert {'plant.mass', 'initial.position', 'wrench_timeout', 'stop_time', 'imu_rate'} <= sim
    assert not any(n.startswith(('gains.', 'vehicle.')) for n in sim)


@pytest.mark.parametrize('cfg', sorted(p.name for p in CONFIG.glob('*.yaml')))
@pytest.mark.parametrize('node', params.NODES)
def test_shipped_configs_are_valid_for_every_node(cfg, node):
    flat = parameters_from_yaml(CONFIG / cfg, node)
    traj = {'trajectory_generator': 'required', 'controller': 'optional'}.get(node, 'none')
    _, values, warnings = check_values(node, flat, traj)
    assert not warnings, warnings
    if node == 'trajectory_generator':
        assert values['trajectory.type'] in TRAJECTORY_TYPES


@pytest.mark.parametrize(
    'key,value,name',
    [
        ('gains.k_p', 0.0, 'gains.k_p'),
        ('gains.k_p', 'x', 'gains.k_p'),
        ('gains.k_p', True, 'gains.k_p'),
        ('vehicle.inertia', [1.0, 2.0], 'vehicle.inertia'),
        ('vehicle.inertia', [1.0, 2.0, float('nan')], 'vehicle.inertia'),
        ('mode', 'fast', 'mode'),
        ('diagnostics_decimation', 0, 'diagnostics_decimation'),
        ('diagnostics_decimation', 2.5, 'diagnostics_decimation'),
        ('gains.kp', 1.0, 'gains.kp'),
    ],
)
def test_bad_values_name_the_parameter(key, value, name):
    flat = parameters_from_yaml(CONFIG / 'paper.yaml')
    flat[key] = value
    with pytest.raises(ParameterError) as exc:
        check_values('controller', flat, 'optional')
    assert exc.value.name == name and str(exc.value).startswith(f"parameter '{name}'")


def test_trajectory_parameters_are_declared_per_type():
    for t in TRAJECTORY_TYPES:
        specs = params.trajectory_parameter_specs(t)
        assert [s.name for s in specs] == ['trajectory.type'] + [
            f'trajectory.{k}' for k in parameter_specs(t)
        ]
        assert all(s.read_only and s.description for s in specs)
    flat = parameters_from_yaml(CONFIG / 'paper.yaml')
    flat['trajectory.amplitude'] = [1.0, 1.0]  # a figure_eight key on a helix
    with pytest.raises(ParameterError, match='trajectory.amplitude'):
        check_values('trajectory_generator', flat, 'required')
    flat = parameters_from_yaml(CONFIG / 'paper.yaml')
    flat['trajectory.omega'] = [0.1]
    with pytest.raises(ParameterError, match='trajectory.omega'):
        check_values('trajectory_generator', flat, 'required')


def test_integers_are_doubles_and_other_nodes_parameters_are_not_warned_about():
    flat = parameters_from_yaml(CONFIG / 'paper.yaml')
    flat['gains.k_q'] = 40
    flat['stop_time'] = 3  # a simulator parameter, in the shared /** section
    _, values, warnings = check_values('controller', flat, 'optional')
    assert values['gains.k_q'] == 40.0 and isinstance(values['gains.k_q'], float)
    assert not warnings
    flat['output'] = '/tmp/bag'  # the recorder's: unknown here, warned, not fatal
    _, _, warnings = check_values('controller', flat, 'optional')
    assert warnings == ["parameter 'output' is not used by the controller node"]


def test_simulator_plant_defaults_to_the_model():
    flat = {'vehicle.mass': 2.0}
    _, values, _ = check_values('simulator', flat, 'none', {'plant.mass': 2.0})
    assert values['plant.mass'] == 2.0


def test_descriptors():
    pytest.importorskip('rcl_interfaces')
    by = {s.name: s for s in params.ALL_SPECS}
    d = params.spec_descriptor(by['gains.k_p'])
    assert not d.read_only and d.floating_point_range[0].from_value == 1e-9 and d.description
    d = params.spec_descriptor(by['vehicle.inertia'])
    assert (
        d.read_only
        and '3 numbers' in d.additional_constraints
        and 'each in' in d.additional_constraints
    )
    d = params.spec_descriptor(by['diagnostics_decimation'])
    assert d.integer_range[0].from_value == 1
    d = params.spec_descriptor(by['mode'])
    assert 'lockstep' in d.additional_constraints and d.read_only


def test_markdown_table_lists_every_node_parameter():
    table = params.markdown_table(params.parameter_table())
    for s in params.ALL_SPECS:
        if s.nodes:
            assert f'`{s.name}`' in table
