"""What the launch files share (plain Python: launch and launch_ros stay in the launch files).

Imported by launch/sim.launch.py and launch/controller.launch.py on a Jazzy install.
"""

from __future__ import annotations

from .config import resolve_config as _resolve

PACKAGE = 'vtol_tracking'


def resolve_config(value: str) -> str:
    """:func:`vtol_tracking.config.resolve_config` as the str a launch file passes on."""
    return str(_resolve(value))


def truthy(value: str) -> bool:
    """A launch argument read as a boolean ('true', '1', 'yes', 'on')."""
    return value.strip().lower() in ('1', 'true', 'yes', 'on')
