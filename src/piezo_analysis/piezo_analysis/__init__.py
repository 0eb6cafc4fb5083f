# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Offline tools: closed-loop runs of the core, recordings, experiments and diagnosis."""
