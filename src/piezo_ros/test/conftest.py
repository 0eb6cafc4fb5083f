# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
