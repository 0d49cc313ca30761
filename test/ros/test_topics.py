"""The topic table is the one source of topic names: the bridges' topic parameters default to
its entries, and the frame of each header follows the table's frame column."""

from __future__ import annotations

import re

import pytest

from vtol_tracking.ros import params, topics

_TOPIC_PARAMS = [
    s
    for s in params.NODE_PARAMETERS
    if s.name.startswith(('px4.', 'mavros.')) and s.description.startswith('topic name:')
]


def _snake(msgtype: str) -> str:
    name = msgtype.rsplit('/', 1)[1]
    return re.sub(r'(?<!^)(?=[A-Z])', '_', name).lower()


def test_every_px4_and_mavros_topic_is_a_parameter():
    assert len(_TOPIC_PARAMS) == 11
    assert sorted(s.default for s in _TOPIC_PARAMS) == sorted(
        t.name
        for t in topics.TOPICS
        if t.msgtype.startswith(('px4_msgs/', 'mavros_msgs/')) and t.publisher != 'simulator'
    )


@pytest.mark.parametrize('spec', _TOPIC_PARAMS, ids=lambda s: s.name)
def test_topic_parameter_defaults_to_the_table_entry_of_its_type(spec):
    entry = topics.BY_NAME[spec.default]
    # px4.vehicle_odometry carries px4_msgs/msg/VehicleOdometry, mavros.state mavros_msgs/State
    assert _snake(entry.msgtype) == spec.name.split('.', 1)[1]


def test_literal_defaults_of_the_bridges():
    d = {s.name: s.default for s in _TOPIC_PARAMS}
    assert d['px4.vehicle_odometry'] == '/fmu/out/vehicle_odometry'
    assert d['px4.vehicle_status'] == '/fmu/out/vehicle_status_v1'
    assert d['px4.vehicle_torque_setpoint'] == '/fmu/in/vehicle_torque_setpoint'
    assert d['mavros.attitude_target'] == 'mavros/setpoint_raw/attitude'


def test_body_frame_headers_are_the_body_frame_topics():
    assert {t.name for t in topics.TOPICS if t.body_frame_header} == {
        'imu',
        'cmd/wrench',
        'cmd/attitude_target',
        'controller/angular_velocity_setpoint',
    }
