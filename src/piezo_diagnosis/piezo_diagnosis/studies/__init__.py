# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The diagnosis' blind studies: hidden effects it must find (:mod:`.blind`, :mod:`.blind_real`)."""
