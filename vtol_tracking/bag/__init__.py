"""Bags: record, write, read, report on, plot and repair rosbag2 MCAP bags.

Modules (imported lazily; ``write``/``read`` and what builds on them need rosbags, ``repair``
mcap, ``plot`` matplotlib; ``contract`` needs neither and is read by the launcher):

* ``contract``  the recorded topics (the subset of vtol_tracking.ros.topics), rate profiles
* ``record``    the recorder's ROS-free half: config, default bag name, write path, status
* ``write``     BagWriter: rosbags' rosbag2 writer with a crash-tolerant, log-time-ordered
                MCAP storage
* ``read``      read_bag: any rosbag2 bag -> numpy series per topic
* ``series``    tracking_series: a bag's signals on the pose stamps (resampling, gaps, matching)
* ``report``    bag_report: topic table and tracking metrics of a bag (``inspect``)
* ``plot``      every figure: plot_series / plot_bag (one PNG each), paper_figure (all in one)
* ``repair``    scan / repair: rebuild a bag whose recorder was killed, or sort one
* ``trace``     write_trace_bag: an offline simulation trace as a bag
* ``loadgen``   a publisher of every recorded topic (tests, benchmarks)
* ``cli``       register(): the inspect, plot and bag subcommands of vtol-tracking

Nothing here imports vtol_tracking.nodes: the recorder node wires ROS to ``record``.
"""
