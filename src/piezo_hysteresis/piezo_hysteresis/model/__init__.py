# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The MPI model Γ (Eq. 5) and its analytic inverse Γ⁻¹ (Eq. 13): operators, thresholds, weights, state."""
