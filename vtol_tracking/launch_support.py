"""What the launch files share (plain Python: launch and launch_ros stay in the launch files).

Imported by launch/sim.launch.py and launch/controller.launch.py on a Jazzy install.
"""

from __future__ import annotations

import os

PACKAGE = 'vtol_tracking'


def resolve_config(value: str) -> str:
    """A params file as given, or a bare name (``paper``, ``mocap.yaml``) in
    share/vtol_tracking/config."""
    if os.path.isfile(value):
        return os.path.abspath(value)
    from ament_index_python.packages import get_package_share_directory

    share = os.path.join(get_package_share_directory(PACKAGE), 'config')
    for name in (value, value + '.yaml'):
        path = os.path.join(share, os.path.basename(name))
        if os.path.isfile(path):
            return path
    raise RuntimeError(
        f"config '{value}' is neither a file nor one of {sorted(os.listdir(share))} in {share}"
    )


def truthy(value: str) -> bool:
    """A launch argument read as a boolean ('true', '1', 'yes', 'on')."""
    return value.strip().lower() in ('1', 'true', 'yes', 'on')
