# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Modified Prandtl-Ishlinskii hysteresis and creep: model, inverse and recursive identification.

A ROS-free core (numpy, proxsuite) shared by the compensator, identifier and stage nodes
and by the offline tools. Paper: "Recursive Online Compensation of Piezoelectric
Nonlinearities via a Modified Prandtl-Ishlinskii Approach"; equation numbers refer to it.
"""
import os

# Single-threaded BLAS and OpenMP unless the user chose otherwise (effective when numpy and
# proxsuite are not loaded yet; env.sh exports the same): with several threads they round
# differently with the thread count and under CPU load, and the ill-conditioned
# one-database identification amplifies that into different runs.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from piezo_hysteresis._checks import ModelError  # noqa: E402
from piezo_hysteresis._kernels import warm_up  # noqa: E402
from piezo_hysteresis.identification.identifier import IdentificationResult, RecursiveIdentifier  # noqa: E402
from piezo_hysteresis.metrics import nrmse  # noqa: E402
from piezo_hysteresis.model.forward import ForwardModel, simulate  # noqa: E402
from piezo_hysteresis.model.inverse import InverseModel, invert  # noqa: E402
from piezo_hysteresis.model.state import OperatorState  # noqa: E402
from piezo_hysteresis.model.structure import ModelStructure  # noqa: E402
from piezo_hysteresis.model.thresholds import (  # noqa: E402
                         creep_eigenvalues,
                         paper_structure,
                         play_thresholds,
                         range_structure,
                         superposition_thresholds,
)
from piezo_hysteresis.model.weights import MPIWeights  # noqa: E402

__all__ = [
    "ForwardModel", "IdentificationResult", "InverseModel", "MPIWeights", "ModelError", "ModelStructure",
    "OperatorState", "RecursiveIdentifier", "creep_eigenvalues", "invert", "nrmse", "paper_structure",
    "play_thresholds", "range_structure", "simulate", "superposition_thresholds", "warm_up",
]
