"""The vendored message packages: equal to upstream, built once into the cache, importable by a
process that takes :func:`vtol_tracking.interfaces.environment`, and usable over DDS."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import textwrap

import pytest

from vtol_tracking import interfaces

SRC = interfaces.source_dir()

# Recorded once from the upstream files (not from the vendored copies): git blob id of the file
# and its RIHS01 type hash, computed with rosbags' ROS2_JAZZY typestore. Upstream commits:
# PX4/px4_msgs release/1.16 392e831c1f659429ca83902e66820d7094591410, mavlink/mavros ros2
# f8f462dd742056bfba96ddda33b129a75dc6de46, ros2/geometry2 jazzy
# 646342c6164e837d69460e3d28e7a025396544f6 (interfaces/README.md).
UPSTREAM = {
    'px4_msgs/msg/OffboardControlMode.msg': (
        '885164a652cb758c7672da2aea96f0cad5750149',
        'RIHS01_e87463f252f320d2f197d1feadd643b8645e5ef53a2b158dccfdf11372e00f9f',
    ),
    'px4_msgs/msg/VehicleAngularVelocity.msg': (
        '6c91f3c0703e710c4f1a4521951487bb0663d692',
        'RIHS01_a9085b1ed1b428c4e7a6c7f5564f3c0b026de1c5791c3362dd1982092a7699da',
    ),
    'px4_msgs/msg/VehicleAttitudeSetpoint.msg': (
        '28aa780699dcc982f34a8b2e7126cd64f4574b2b',
        'RIHS01_b32689c55cd7dfeb33cb06faeef7c4a7cebc1d4a58acedcc73ec16951304662b',
    ),
    'px4_msgs/msg/VehicleCommand.msg': (
        '96162e9f89f9e784db63f2a4a7a5f047fd997637',
        'RIHS01_1f0ab537807e2e20e04826633ea2c52e5431bea8eb0187152ff23bd07f1dd30b',
    ),
    'px4_msgs/msg/VehicleCommandAck.msg': (
        'c11a5f8c5dfdc0dbcbe10e504a812eb31046a868',
        'RIHS01_36038d69f9db90980fb8fe154f27f22dffed0c35e530b32413cf0456aa8a29e2',
    ),
    'px4_msgs/msg/VehicleOdometry.msg': (
        'f4d600d2b81e2dc97a8838fd18308dd333675641',
        'RIHS01_4295b96ad312084aa35c84bdcec65ba2f57eb4f6a293d57d52d95acbe99ff817',
    ),
    'px4_msgs/msg/VehicleStatus.msg': (
        '0a94fde86c896b8ce55078105c4c4eb96a5d4820',
        'RIHS01_828bddbb7d4c2aa6ad93757955f6893be1ec5d8f11885ec7715bcdd76b5226c9',
    ),
    'px4_msgs/msg/VehicleThrustSetpoint.msg': (
        '444ee50032b05a5988bb483a9b1b5602d86c9989',
        'RIHS01_5b8b4a61e95ed82423c5fc0f84ecf29f9826a133865b9ffffa1be73977bff738',
    ),
    'px4_msgs/msg/VehicleTorqueSetpoint.msg': (
        'c20519b16e3d4f2f2a47c713b9f168939e3cb3c6',
        'RIHS01_d7b656099f58e33581992e4935818baf4ae9d7b0b2d28e03e9a67a21c8e1cb0e',
    ),
    'mavros_msgs/msg/AttitudeTarget.msg': (
        'a62712bc698f5cf23d6fb8ac0bd75957647e1241',
        'RIHS01_4b73630cb236d7e19f68f2366a565145460c507603df32bc3ff209554b88fe10',
    ),
    'mavros_msgs/msg/State.msg': (
        'db00886829d8c5859b68d3ab3c44ea62907c7062',
        'RIHS01_11ba7686163d22281871f1cb42557e8957407469b0be813bdb1a8922c66e3131',
    ),
    'tf2_msgs/msg/TFMessage.msg': (
        'fda1e4d0985406667d26b7b36cbbedc9bb497074',
        'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087',
    ),
}

#: Message types the vendored ones use, taken from rosbags' Jazzy typestore.
DEPENDENCIES = (
    'builtin_interfaces/msg/Time',
    'std_msgs/msg/Header',
    'geometry_msgs/msg/Vector3',
    'geometry_msgs/msg/Quaternion',
    'geometry_msgs/msg/Transform',
    'geometry_msgs/msg/TransformStamped',
)


def _typename(rel: str) -> str:
    return rel[: -len('.msg')]


def _git_blob_id(data: bytes) -> str:
    return hashlib.sha1(b'blob %d\0' % len(data) + data).hexdigest()


def _typestore():
    """rosbags typestore with the dependencies and every vendored definition registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    store = get_typestore(Stores.EMPTY)
    store.register({name: jazzy.fielddefs[name] for name in DEPENDENCIES})
    for rel in UPSTREAM:
        store.register(get_types_from_msg((SRC / rel).read_text(), _typename(rel)))
    return store


# --- the vendored files (no build) ---------------------------------------------------------------
def test_the_vendored_files_are_the_recorded_ones():
    found = sorted(
        p.relative_to(SRC).as_posix()
        for pkg in interfaces.PACKAGES
        for p in (SRC / pkg / 'msg').glob('*.msg')
    )
    assert found == sorted(UPSTREAM)


@pytest.mark.parametrize('rel', sorted(UPSTREAM))
def test_each_vendored_file_is_byte_equal_to_upstream(rel):
    assert _git_blob_id((SRC / rel).read_bytes()) == UPSTREAM[rel][0]


@pytest.mark.parametrize('rel', sorted(UPSTREAM))
def test_each_vendored_definition_has_the_upstream_rihs01_hash(rel):
    pytest.importorskip('rosbags')
    assert _typestore().hash_rihs01(_typename(rel)) == UPSTREAM[rel][1]


def test_a_changed_field_changes_the_rihs01_hash():
    """The hash check can fail: one field's type changed gives another hash."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    rel = 'px4_msgs/msg/VehicleThrustSetpoint.msg'
    text = (SRC / rel).read_text().replace('float32[3] xyz', 'float64[3] xyz')
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, _typename(rel)))
    assert store.hash_rihs01(_typename(rel)) != UPSTREAM[rel][1]


def test_the_cache_key_follows_the_files_not_their_location(tmp_path):
    copy = tmp_path / 'interfaces'
    shutil.copytree(SRC, copy)
    assert interfaces.cache_key(copy) == interfaces.cache_key(SRC)
    msg = copy / 'px4_msgs' / 'msg' / 'VehicleOdometry.msg'
    msg.write_text(msg.read_text() + '# one more comment\n')
    assert interfaces.cache_key(copy) != interfaces.cache_key(SRC)
    (copy / interfaces.CMAKE_FIX).write_text('# changed recipe\n')
    assert len({interfaces.cache_key(copy), interfaces.cache_key(SRC)}) == 2


def test_the_cache_lives_under_xdg_cache_home(monkeypatch, tmp_path):
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    assert interfaces.cache_root() == tmp_path / 'vtol_tracking' / 'interfaces'


def test_without_a_build_nothing_pretends_to_be_there(monkeypatch, tmp_path):
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))  # an empty cache
    assert interfaces.find_install() is None
    assert interfaces.environment() is None
    assert not interfaces.available('px4_msgs')
    with pytest.raises(interfaces.InterfacesMissing) as exc:
        interfaces.import_msgs('px4_msgs')
    text = str(exc.value)
    assert 'vtol-tracking interfaces build' in text
    assert 'apt install ros-jazzy-px4-msgs' in text and 'from source' in text


def test_the_module_imports_no_ros_and_the_actuators_only_numpy():
    code = (
        'import sys, vtol_tracking.interfaces, vtol_tracking.interfaces_cli, '
        'vtol_tracking.core.actuators; '
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'px4_msgs', 'mavros_msgs', 'tf2_msgs', 'geometry_msgs', 'std_msgs')))"
    )
    p = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == '[]'


def test_missing_build_tools_are_named_with_how_to_get_them(monkeypatch, tmp_path):
    real_which = shutil.which
    monkeypatch.setattr(
        interfaces.shutil, 'which', lambda name: None if name == 'cmake' else real_which(name)
    )
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))  # nothing cached: build() must build
    assert 'cmake (apt-get install cmake)' in interfaces.missing_build_tools()
    with pytest.raises(interfaces.InterfacesError, match='apt-get install cmake'):
        interfaces.build()
    assert not (tmp_path / 'vtol_tracking' / 'interfaces' / interfaces.cache_key()).exists()


def test_an_unfinished_build_is_not_used(monkeypatch, tmp_path):
    """A build that died before writing its marker is not valid; build() would redo it."""
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path))
    install = interfaces.cache_root() / interfaces.cache_key() / 'install'
    for pkg in interfaces.PACKAGES:
        (install / 'share' / pkg).mkdir(parents=True)
        (install / 'share' / pkg / 'package.xml').write_text('<package/>')
    assert not interfaces.is_valid(install) and interfaces.find_install() is None


# --- the build -----------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def install():
    """The cached install space (built here if `make interfaces` has not built it)."""
    missing = interfaces.missing_build_tools()
    if missing:
        pytest.skip('build tools missing (make venv installs them): ' + '; '.join(missing))
    return interfaces.build()


def test_a_second_build_reuses_the_cache(install):
    before = interfaces.read_marker(install)
    assert before['key'] == interfaces.cache_key()
    assert interfaces.build() == install
    assert interfaces.read_marker(install)['build_id'] == before['build_id']  # not rebuilt
    assert install == interfaces.cache_root() / interfaces.cache_key() / 'install'


@pytest.mark.parametrize('rel', sorted(UPSTREAM))
def test_the_built_type_description_has_the_upstream_hash(install, rel):
    pkg, _, name = _typename(rel).split('/')
    desc = json.loads((install / 'share' / pkg / 'msg' / f'{name}.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in desc['type_hashes']}
    assert hashes[_typename(rel)] == UPSTREAM[rel][1]


_ROUND_TRIP = textwrap.dedent(
    """
    import json
    from px4_msgs.msg import VehicleOdometry
    from mavros_msgs.msg import AttitudeTarget
    from tf2_msgs.msg import TFMessage
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import deserialize_message, serialize_message
    import px4_msgs

    odo = VehicleOdometry(timestamp=123456789, pose_frame=VehicleOdometry.POSE_FRAME_NED,
                          position=[1.0, -2.0, -3.5], q=[1.0, 0.0, 0.0, 0.0], quality=-7)
    raw = serialize_message(odo)
    back = deserialize_message(raw, VehicleOdometry)
    att = deserialize_message(serialize_message(AttitudeTarget(
        type_mask=AttitudeTarget.IGNORE_ROLL_RATE, thrust=0.625)), AttitudeTarget)
    tf = TFMessage(transforms=[TransformStamped(child_frame_id='base_link')])
    tf_back = deserialize_message(serialize_message(tf), TFMessage)
    print(json.dumps({
        'module': px4_msgs.__file__,
        'cdr': raw.hex(),
        'odo': [back.timestamp, back.pose_frame, back.position.tolist(), back.q.tolist(),
                back.quality],
        'att': [att.type_mask, att.thrust],
        'tf': [t.child_frame_id for t in tf_back.transforms],
    }))
    """
)


def test_a_process_with_the_environment_imports_and_round_trips_the_messages(install):
    env = interfaces.environment()
    p = subprocess.run(
        [sys.executable, '-c', _ROUND_TRIP], env=env, capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out['module'].startswith(str(install))
    assert out['odo'] == [123456789, 1, [1.0, -2.0, -3.5], [1.0, 0.0, 0.0, 0.0], -7]
    assert out['att'] == [1, 0.625]
    assert out['tf'] == ['base_link']
    # an independent CDR reader (rosbags, from the vendored text) decodes rclpy's bytes
    # (padding bytes are unspecified, so the bytes themselves are not compared)
    odo = _typestore().deserialize_cdr(bytes.fromhex(out['cdr']), 'px4_msgs/msg/VehicleOdometry')
    assert (odo.timestamp, odo.pose_frame, odo.quality, odo.reset_counter) == (123456789, 1, -7, 0)
    assert odo.position.tolist() == [1.0, -2.0, -3.5] and odo.q.tolist() == [1.0, 0.0, 0.0, 0.0]
    assert odo.velocity_variance.tolist() == [0.0, 0.0, 0.0]


def test_import_msgs_makes_the_cache_importable_in_this_process(install):
    script = textwrap.dedent(
        """
        from vtol_tracking import interfaces
        msg = interfaces.import_msgs('px4_msgs')
        from rclpy.serialization import deserialize_message, serialize_message
        sp = msg.VehicleThrustSetpoint(xyz=[0.0, 0.0, -0.5])
        back = deserialize_message(serialize_message(sp), msg.VehicleThrustSetpoint)
        print(interfaces.origin('px4_msgs'), back.xyz.tolist(), msg.__file__)
        """
    )
    p = subprocess.run(
        [sys.executable, '-c', script], capture_output=True, text=True, timeout=120
    )  # started without environment(): LD_LIBRARY_PATH does not name the cache
    assert p.returncode == 0, p.stderr
    origin, rest = p.stdout.split(' ', 1)
    assert origin == 'cache' and rest.startswith('[0.0, 0.0, -0.5]') and str(install) in rest


_LISTEN = textwrap.dedent(
    """
    import json, sys
    import rclpy
    from px4_msgs.msg import VehicleTorqueSetpoint
    rclpy.init()
    node = rclpy.create_node('listener')
    got = []
    node.create_subscription(VehicleTorqueSetpoint, 'fmu/in/vehicle_torque_setpoint',
                             got.append, 10)
    while rclpy.ok() and not got:
        rclpy.spin_once(node, timeout_sec=0.1)
    m = got[0]
    print(json.dumps([m.timestamp, m.xyz.tolist()]), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    """
)

_TALK = textwrap.dedent(
    """
    import time
    import rclpy
    from px4_msgs.msg import VehicleTorqueSetpoint
    rclpy.init()
    node = rclpy.create_node('talker')
    pub = node.create_publisher(VehicleTorqueSetpoint, 'fmu/in/vehicle_torque_setpoint', 10)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:  # until the parent stops us
        pub.publish(VehicleTorqueSetpoint(timestamp=42, xyz=[0.25, -0.5, 0.125]))
        rclpy.spin_once(node, timeout_sec=0.05)
    """
)


def test_a_px4_message_crosses_processes_over_dds(install, ros_env):
    env = interfaces.environment(ros_env)
    listener = subprocess.Popen(
        [sys.executable, '-c', _LISTEN],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    talker = subprocess.Popen(
        [sys.executable, '-c', _TALK],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        out, err = listener.communicate(timeout=90)
    finally:
        talker.kill()
        talker.wait(timeout=30)
        if listener.poll() is None:
            listener.kill()
            listener.wait(timeout=30)
    assert listener.returncode == 0, err
    assert json.loads(out.splitlines()[-1]) == [42, [0.25, -0.5, 0.125]]


def test_the_cli_prints_the_install_and_the_env(install):
    exe = [sys.executable, '-m', 'vtol_tracking.interfaces_cli']
    p = subprocess.run([*exe, 'build', '--quiet'], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == str(install)
    e = subprocess.run([*exe, 'env'], capture_output=True, text=True, timeout=60)
    assert e.returncode == 0, e.stderr
    shell = subprocess.run(
        ['bash', '-c', f'PYTHONPATH=/x; eval "$({" ".join(exe)} env)"; echo "$PYTHONPATH"'],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        shell.stdout.strip() == f'/x:{install}/lib/python{sys.version_info[0]}.'
        f'{sys.version_info[1]}/site-packages'
    )
