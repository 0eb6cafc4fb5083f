# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
