"""Modified Prandtl-Ishlinskii hysteresis and creep: model, inverse and recursive identification.

A ROS-free core (numpy, proxsuite) shared by the compensator, identifier and stage nodes
and by the offline tools. Paper: "Recursive Online Compensation of Piezoelectric
Nonlinearities via a Modified Prandtl-Ishlinskii Approach"; equation numbers refer to it.
"""
from ._checks import ModelError
from .forward import ForwardModel, simulate
from .identifier import IdentificationResult, RecursiveIdentifier
from .inverse import InverseModel, invert
from .metrics import nrmse
from .state import OperatorState
from .structure import ModelStructure
from .thresholds import creep_eigenvalues, paper_structure, play_thresholds, superposition_thresholds
from .weights import MPIWeights

__all__ = [
    "ForwardModel", "IdentificationResult", "InverseModel", "MPIWeights", "ModelError", "ModelStructure",
    "OperatorState", "RecursiveIdentifier", "creep_eigenvalues", "invert", "nrmse", "paper_structure",
    "play_thresholds", "simulate", "superposition_thresholds",
]
