# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Helpers for the node packages' tests: capture publishes, one rclpy context per module."""
from __future__ import annotations

import os


class Capture(list):
    """Stands in for a publisher: ``publish(msg)`` appends the message.

    ``subscribers`` is what :meth:`get_subscription_count` reports (matched readers).
    """

    topic_name = "/capture"

    def __init__(self, subscribers: int = 1):
        super().__init__()
        self.subscribers = subscribers

    def publish(self, msg) -> None:
        self.append(msg)

    def get_subscription_count(self) -> int:
        return self.subscribers


def isolate_ros(domain_id: int) -> None:
    """Own DDS domain, loopback only (call before rclpy.init; colcon runs packages in parallel)."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(domain_id))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def ros_context():
    """Generator for a module-scoped pytest fixture: ``rclpy.init()`` ... ``rclpy.shutdown()``."""
    import rclpy
    rclpy.init()
    try:
        yield
    finally:
        rclpy.shutdown()
