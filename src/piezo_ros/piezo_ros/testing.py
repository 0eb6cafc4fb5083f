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


#: The ROS domains the tests choose among (ROS recommends 0-101 on Linux; 0 is everyone's default).
DOMAINS = range(1, 102)
_held: dict = {}          # domain id -> the socket that holds it for this process' life


def _in_use_by_dds(domain_id: int) -> bool:
    """A DDS participant of that domain on this host: the first one binds its unicast
    discovery port, 7410 + 250 d (the RTPS well-known ports, Fast DDS' defaults).
    """
    import socket
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind(("127.0.0.1", 7410 + 250 * domain_id))
    except OSError:
        return True
    finally:
        probe.close()
    return False


def free_domain_id() -> int:
    """A ROS domain no other process on this machine holds or uses, held for this process' life.

    Each test process (colcon runs packages in parallel; two clones may test at once) holds
    its domain with an abstract Unix socket (Linux; gone with the process, no file left) and
    skips domains a DDS participant already uses. The same id for every call of a process.
    """
    import random
    import socket
    if _held:
        return next(iter(_held))
    ids = list(DOMAINS)
    random.Random(os.getpid()).shuffle(ids)
    for domain_id in ids:
        holder = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            holder.bind(f"\0piezo_mpi-ros-domain-{domain_id}")
        except OSError:
            holder.close()
            continue
        if _in_use_by_dds(domain_id):
            holder.close()
            continue
        _held[domain_id] = holder
        return domain_id
    raise RuntimeError(f"no free ROS domain among {DOMAINS.start}..{DOMAINS.stop - 1}")


def isolate_ros() -> int:
    """A domain of this process' own (:func:`free_domain_id`), loopback only, for rclpy and every
    process it starts; call before rclpy.init. Returns the domain id.
    """
    domain_id = free_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return domain_id


def ros_context():
    """Generator for a module-scoped pytest fixture: ``rclpy.init()`` ... ``rclpy.shutdown()``."""
    import rclpy
    rclpy.init()
    try:
        yield
    finally:
        rclpy.shutdown()
