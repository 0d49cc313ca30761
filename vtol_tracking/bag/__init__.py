"""Bags: record (nodes/recorder.py), write, read, inspect, plot and repair rosbag2 MCAP bags.

Modules (imported lazily; only ``write``/``read`` need rosbags, ``plot`` needs matplotlib):

* ``contract``  the topics of a run, their types and fallback QoS, rate-limit profiles
* ``write``     BagWriter: rosbags' rosbag2 writer with a crash-tolerant MCAP storage
* ``read``      read_bag: any rosbag2 bag -> numpy series per topic
* ``inspect``   summarize / tracking_series: topic table and tracking metrics of a bag
* ``metrics``   pure helpers (resampling, quaternions, gaps, command matching)
* ``plot``      plot_series: the paper's figures from plain series
* ``repair``    scan / repair: rebuild a bag whose recorder was killed
* ``trace``     write_trace_bag: an offline simulation trace as a bag
* ``loadgen``   a publisher of every contract topic (tests, benchmarks)
* ``cli``       register(): the inspect, plot and bag subcommands of vtol-tracking
"""
