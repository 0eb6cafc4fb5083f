# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated XYZ200M stage (three axes) and the optional physics it can switch on."""
