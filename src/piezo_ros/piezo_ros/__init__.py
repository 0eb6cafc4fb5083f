# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""ROS 2 glue shared by the nodes: QoS, message conversion, parameter declaration, readiness,
diagnostics and the ``main()`` pattern. The maths stays in the ROS-free ``piezo_hysteresis``.
"""
