"""What every node's ROS plumbing shares: the main() life cycle and /diagnostics messages.

rclpy and diagnostic_msgs are imported inside the functions, so the core stays importable
(and testable) without ROS.
"""
from __future__ import annotations

import signal
import sys

from ._checks import ModelError

OK, WARN, ERROR = 0, 1, 2   # diagnostic_msgs/DiagnosticStatus levels


def status(name: str, hardware_id: str, level: int, message: str, values: dict):
    """A DiagnosticStatus with every value as a string."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    return DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def publish_diagnostics(node, publisher, statuses) -> None:
    """Publish one stamped DiagnosticArray on ``publisher``."""
    from diagnostic_msgs.msg import DiagnosticArray
    array = DiagnosticArray(status=list(statuses))
    array.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(array)


def run_node(factory, name: str, args=None, spin=None) -> int:
    """``rclpy.init``, build the node, spin, and always clean up (the Jazzy ``main()`` pattern).

    A :class:`ModelError` from the factory (bad parameters) ends with exit code 2 and one
    line on stderr. ``spin(node)`` replaces ``rclpy.spin`` for nodes with their own loop.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        (spin or rclpy.spin)(node)
    except ModelError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # Ctrl-C on `ros2 launch` reaches every node twice, from the terminal and from launch
        # shutting its children down: a second SIGINT during the clean-up must not interrupt it.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
