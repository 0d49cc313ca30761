"""Every exit code of the package's processes: the node executables and the ``vtol-tracking``
bag subcommands (inspect, plot, replay, bag ...).

A module of its own so that the modules that return them (:mod:`vtol_tracking.ros.runtime`, the
nodes, :mod:`vtol_tracking.bag.cli` and the subcommands it registers, such as
:mod:`vtol_tracking.bag.replay`) import it, not each other.
"""

# --- node processes (ros2 run vtol_tracking <node>) ------------------------------------------
#: a clean shutdown (SIGINT, SIGTERM, the run's end)
EXIT_OK = 0
#: an unhandled error in the node (the log has the traceback)
EXIT_ERROR = 1
#: a parameter was refused at start (the message names it)
EXIT_BAD_PARAMETER = 2
#: the lockstep simulator waited ``wrench_timeout`` for a command that never came
EXIT_TIMEOUT = 3

# --- bag subcommands ---------------------------------------------------------------------------
#: the bag is damaged or unreadable (the message says what to run)
EXIT_BAG = 1
#: bad usage or a missing optional dependency (the message says what to install)
EXIT_USAGE = 2
