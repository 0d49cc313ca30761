"""Start, watch and stop the package's nodes as processes (`vtol-tracking sim`).

* :mod:`.processes` - the node processes: argv as ``ros2 run`` would start them, start, stop.
* :mod:`.monitor` - the launcher's own node: status and outputs of the vehicle, the start gate.
* :mod:`.report` - the progress line, the summary, the bag's report.
* :mod:`.sim` - the command itself.
"""

from .processes import (  # noqa: F401
    BRIDGES,
    NODE_NAMES,
    RECORDER,
    START_GATE,
    NodeProcess,
    node_command,
    normalize_namespace,
    start_node,
    start_vehicle,
    stop_processes,
)
from .sim import main, register  # noqa: F401
