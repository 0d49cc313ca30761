"""The package's ROS 2 nodes: each module wires one node; its ``main`` is the entry point."""

import os

# Each node runs its numpy on one thread, on 3-vectors: OpenBLAS's thread pool only costs its
# start (about 0.1 s of CPU per process). Before numpy is first imported; a value set wins.
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
