# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Bringing the tracking loop up: its processes (:mod:`.loop_processes`, :mod:`.run_loop`, the
launch file), the demo, the tracking report of a bag, one configuration via ROS against offline.
"""
