"""Every exception class of the package, in one place (as rosbags keeps rosbag2/errors.py).

No imports beyond the standard library: the numpy core, the ROS boundary and the bag tools all
raise from here. Each message says what to fix and where.
"""

from __future__ import annotations


class VtolTrackingError(Exception):
    """Base of the package's own errors."""


class ParameterError(VtolTrackingError, ValueError):
    """A parameter value a node refuses; ``str()`` starts with the parameter's name.

    The nodes turn it into exit code 2 (:mod:`vtol_tracking.ros.runtime`).
    """

    def __init__(self, name: str, message: str):
        super().__init__(f"parameter '{name}': {message}")
        self.name = name


class TrajectorySpecError(VtolTrackingError, ValueError):
    """A trajectory spec the families refuse; ``key`` names the offending parameter."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


class ExtractionError(VtolTrackingError, ValueError):
    """F violates condition (8): F = (0, 0, x) with x >= g, so (6)-(7) are undefined."""


class CdrError(VtolTrackingError, ValueError):
    """Bytes that are not the expected little-endian CDR layout."""


class BagReadError(VtolTrackingError, RuntimeError):
    """The bag cannot be read or lacks a topic asked for (the message says which)."""


class BagWriteError(VtolTrackingError, RuntimeError):
    """A bag cannot be written as asked (the message says what to change)."""


class RepairError(VtolTrackingError, RuntimeError):
    """A bag that cannot be repaired (the message says why)."""


class InterfacesError(VtolTrackingError, RuntimeError):
    """The vendored message packages cannot be built (the text lists what is missing and how to
    get it, or holds the build log's tail)."""


class InterfacesMissing(VtolTrackingError, ImportError):
    """A message package (px4_msgs, ...) is neither installed (ROS) nor built in the cache; the
    text says how to get it. A bridge node exits 2 on it."""


class ReplayError(VtolTrackingError, ValueError):
    """A bag that cannot be replayed as asked (no parameters and no --config, no pose topic, a
    topic of the wrong type); the message says what to give."""


class PlotUnavailable(VtolTrackingError, ImportError):
    """matplotlib is not installed (a plain ``pip install .`` lacks the ``plot`` extra); the
    message says which extra to install."""
