"""Exit codes of the ``vtol-tracking`` bag subcommands (inspect, plot, replay, bag ...).

A module of its own so that :mod:`vtol_tracking.bag.cli` and the subcommands it registers
(:mod:`vtol_tracking.bag.replay`) both import it, not each other.
"""

#: ok
EXIT_OK = 0
#: the bag is damaged or unreadable (the message says what to run)
EXIT_BAG = 1
#: bad usage or a missing optional dependency (the message says what to install)
EXIT_USAGE = 2
