# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Recordings as files, ROS-free: CSV (``t,x,y``, :mod:`.recording`) and the loop's rosbag2
recordings (:mod:`.bag`, through the rosbags library).
"""
