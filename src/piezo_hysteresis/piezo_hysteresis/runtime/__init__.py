# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""What runs per sample in the loop: the feedforward compensator, databases, restart handover,
the planner's trajectories, weights files and the nodes' parameter specs (all ROS-free).
"""
