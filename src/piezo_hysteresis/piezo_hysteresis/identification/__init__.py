# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Recursive identification: the regressor (Eq. 17-18), per-database A_i and b_i, Kuhnen's
constraints and the ProxQP step.
"""
