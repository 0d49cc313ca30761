"""The middleware profile of a run: Fast DDS participants seen within 0.25 s of their start, and
heartbeats fast enough for 500 Hz reliable streams.

No rclpy import: the launcher sets this in the environment of the node processes it starts.
See config/fastdds_profile.xml for why.
"""

from __future__ import annotations

import os
from pathlib import Path

PROFILE_NAME = 'fastdds_profile.xml'
#: Fast DDS 2.x (Jazzy) reads the first, Fast DDS 3.x the second. The file is written for 2.x,
#: so only the first is set; either one set by the user means: leave the middleware alone.
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def profile_path() -> Path | None:
    """config/fastdds_profile.xml of the source tree, or of the installed share; None if absent."""
    here = Path(__file__).resolve().parents[2] / 'config' / PROFILE_NAME
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory('vtol_tracking')) / 'config' / PROFILE_NAME
    except Exception:  # noqa: BLE001 - no ament index (pip install without the share dir)
        return None
    return share if share.is_file() else None


def profile_env(environ=None) -> dict:
    """Variables to add to a node's environment for the package's Fast DDS profile.

    Empty when the user chose a profile of their own, or a middleware other than Fast DDS.
    """
    env = os.environ if environ is None else environ
    if any(env.get(v) for v in PROFILE_VARIABLES):
        return {}
    if env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') not in (
        'rmw_fastrtps_cpp',
        'rmw_fastrtps_dynamic_cpp',
    ):
        return {}
    path = profile_path()
    return {PROFILE_VARIABLES[0]: str(path)} if path else {}
