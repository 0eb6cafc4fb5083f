# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Offline experiments on the core: the paper's closed loop (:mod:`.closed_loop`), its table and
figures and MPI fits of recordings (:mod:`.experiment`), with the nodes' shipped parameter files
(:mod:`.params_files`).
"""
