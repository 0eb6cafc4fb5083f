# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The system tests' ROS domain: one of this test process' own, free on this machine
(piezo_ros.testing.free_domain_id), for rclpy here and every process the tests start.
"""
from piezo_ros.testing import isolate_ros

isolate_ros()
