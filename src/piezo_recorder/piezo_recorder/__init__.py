# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The recorder node: the loop's topics to a rosbag2 through rosbags."""
