"""Direct CDR (XCDR1, little endian) packing and unpacking of the hot-path messages.

rclpy turns every received message into a tree of Python objects (~10-20 us for a
PoseStamped) and every published one back; at 500 Hz with seven inputs per control step that
is most of a step's budget. With ``raw=True`` subscriptions and ``publish(bytes)`` the nodes
read and write the few fields they need with one ``struct`` call instead. This is only a
serialization shortcut: the bytes on the wire are those rclpy would produce (test/ros/test_cdr.py
checks it against rclpy.serialization for every layout here), and the nodes fall back to
ordinary messages with ``raw_io: false``.

Layout (ROS 2 messages over DDS, XCDR1 = encapsulation 00 01 00 00): after the 4-byte
encapsulation header, ``std_msgs/Header`` is int32 sec, uint32 nanosec, uint32 string length
(including the NUL), the characters and the NUL; the float64 fields that follow are aligned to
8 bytes counted from the end of the encapsulation header.
"""

from __future__ import annotations

import struct

from ..errors import CdrError

_ENCAP_LE = b'\x00\x01\x00\x00'
_HDR = struct.Struct('<iII')  # sec, nanosec, frame_id length
_D3 = struct.Struct('<3d')
_D4 = struct.Struct('<4d')
_D7 = struct.Struct('<7d')
_II = struct.Struct('<iI')
_U32 = struct.Struct('<I')


def _data_offset(buf, name_len: int) -> int:
    """Offset (in buf) of the first float64 after a header whose frame_id has name_len bytes."""
    end = 12 + name_len  # relative to the data start (buf[4])
    return 4 + ((end + 7) & ~7)


def header(buf):
    """(stamp ns, offset of the first float64 after the header) of a CDR buffer with a Header."""
    if buf[:4] != _ENCAP_LE:
        raise CdrError(f'not little-endian XCDR1 (encapsulation {bytes(buf[:4]).hex()})')
    sec, nsec, n = _HDR.unpack_from(buf, 4)
    return sec * 1_000_000_000 + nsec, _data_offset(buf, n)


def frame_id(buf) -> str:
    """The header's frame_id of a CDR buffer with a Header."""
    n = _U32.unpack_from(buf, 12)[0]
    return bytes(buf[16 : 15 + n]).decode(errors='replace') if n else ''


def unpack_pose_stamped(buf):
    """PoseStamped bytes -> (ns, (x, y, z, qx, qy, qz, qw))."""
    ns, off = header(buf)
    return ns, _D7.unpack_from(buf, off)


def unpack_vector3_stamped(buf):
    """Vector3Stamped bytes (or the first Vector3 of AccelStamped / TwistStamped / WrenchStamped)
    -> (ns, (x, y, z))."""
    ns, off = header(buf)
    return ns, _D3.unpack_from(buf, off)


def unpack_imu_angular_velocity(buf):
    """sensor_msgs/Imu bytes -> (ns, (wx, wy, wz)); skips orientation (4), its covariance (9)."""
    ns, off = header(buf)
    return ns, _D3.unpack_from(buf, off + 13 * 8)


def unpack_wrench_stamped(buf):
    """WrenchStamped bytes -> (ns, (fx, fy, fz, tx, ty, tz))."""
    ns, off = header(buf)
    return ns, struct.unpack_from('<6d', buf, off)


def unpack_clock(buf):
    """rosgraph_msgs/Clock bytes -> ns."""
    if buf[:4] != _ENCAP_LE:
        raise CdrError('not little-endian XCDR1')
    sec, nsec = _II.unpack_from(buf, 4)
    return sec * 1_000_000_000 + nsec


class StampedPacker:
    """Packs ``<Header frame_id> + n float64`` messages (PoseStamped: 7, WrenchStamped: 6,
    Vector3Stamped: 3, AccelStamped / TwistStamped: 6, Odometry-like layouts via ``tail``).

    ``pack(ns, *values)`` returns the bytes to ``publish``; the frame id is fixed at creation.
    """

    def __init__(self, frame_id: str, n_doubles: int, tail: bytes = b''):
        name = frame_id.encode() + b'\x00'
        end = 12 + len(name)
        pad = ((end + 7) & ~7) - end
        self._struct = struct.Struct(f'<4siII{len(name)}s{pad}x{n_doubles}d')
        self._name = name
        self._tail = tail
        self.n = n_doubles

    def pack(self, ns: int, *values) -> bytes:
        sec, nsec = divmod(ns, 1_000_000_000)
        b = self._struct.pack(_ENCAP_LE, sec, nsec, len(self._name), self._name, *values)
        return b + self._tail if self._tail else b


class StampedUnpacker:
    """Reads ``<Header> + strings more strings + n float64`` messages: the reverse of
    :class:`StampedPacker` (Odometry and TransformStamped carry child_frame_id: strings=1).

    ``unpack(buf)`` returns (stamp ns, the n float64s); it raises CdrError for bytes that are
    not little-endian XCDR1 and struct.error for bytes too short.
    """

    def __init__(self, n_doubles: int, strings: int = 0):
        self._doubles = struct.Struct(f'<{n_doubles}d')
        self._strings = strings

    def unpack(self, buf):
        if buf[:4] != _ENCAP_LE:
            raise CdrError(f'not little-endian XCDR1 (encapsulation {bytes(buf[:4]).hex()})')
        sec, nsec, n = _HDR.unpack_from(buf, 4)
        end = 12 + n  # relative to the data start (buf[4])
        for _ in range(self._strings):
            end = (end + 3) & ~3
            end += 4 + _U32.unpack_from(buf, 4 + end)[0]
        return sec * 1_000_000_000 + nsec, self._doubles.unpack_from(buf, 4 + ((end + 7) & ~7))


class OdometryPacker:
    """nav_msgs/Odometry: Header, child_frame_id, pose (7 float64), its covariance (36), twist
    (6), its covariance (36); the covariances zero."""

    def __init__(self, frame_id: str, child_frame_id: str):
        a, b = frame_id.encode() + b'\x00', child_frame_id.encode() + b'\x00'
        end = 12 + len(a)
        pad_a = ((end + 3) & ~3) - end
        end += pad_a + 4 + len(b)
        pad_b = ((end + 7) & ~7) - end
        self._struct = struct.Struct(f'<4siII{len(a)}s{pad_a}xI{len(b)}s{pad_b}x7d288x6d288x')
        self._a, self._b = a, b

    def pack(self, ns: int, pose7, twist6) -> bytes:
        sec, nsec = divmod(ns, 1_000_000_000)
        a, b = self._a, self._b
        return self._struct.pack(_ENCAP_LE, sec, nsec, len(a), a, len(b), b, *pose7, *twist6)


class ImuPacker:
    """sensor_msgs/Imu: orientation, angular_velocity, linear_acceleration; covariances zero
    (meaning 'unknown' is -1 in element 0 by REP-145; zero = 'known, not given' as rclpy's
    default message)."""

    def __init__(self, frame_id: str):
        name = frame_id.encode() + b'\x00'
        end = 12 + len(name)
        pad = ((end + 7) & ~7) - end
        self._struct = struct.Struct(f'<4siII{len(name)}s{pad}x4d72x3d72x3d72x')
        self._name = name

    def pack(self, ns: int, q, w, a) -> bytes:
        sec, nsec = divmod(ns, 1_000_000_000)
        return self._struct.pack(_ENCAP_LE, sec, nsec, len(self._name), self._name, *q, *w, *a)


class ClockPacker:
    _S = struct.Struct('<4siI')

    def pack(self, ns: int) -> bytes:
        sec, nsec = divmod(ns, 1_000_000_000)
        return self._S.pack(_ENCAP_LE, sec, nsec)
