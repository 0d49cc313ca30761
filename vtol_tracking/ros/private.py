"""A node of its own for code that spins it itself: the launcher's monitor, the tests' listeners.

No rclpy import at module level: the launcher imports this before it knows ROS is needed.
"""

from __future__ import annotations


class PrivateNode:
    """An rclpy node in a context of its own, spun by its owner (the launcher's monitor, tests).

    The own context keeps it apart from any other rclpy use in the process; no signal handlers
    are installed (the owner handles SIGINT). ``close()`` shuts down executor, node and context.
    """

    def __init__(
        self,
        name: str,
        namespace: str | None = None,
        domain_id: int | None = None,
        executor: str = 'events',
    ):
        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self.context = rclpy.Context()
        kw = {} if domain_id is None else {'domain_id': domain_id}
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO, **kw)
        self.node = Node(name, namespace=namespace, context=self.context)
        from .runtime import make_executor

        self.executor = make_executor(executor, context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            self._rclpy.try_shutdown(context=self.context)
