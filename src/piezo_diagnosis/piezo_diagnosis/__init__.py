# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Mismatch diagnosis: where a simulation and a recording differ, which physics was left out.

``diagnose`` (``ros2 run piezo_diagnosis diagnose``) is the command; :class:`Diagnosis`
the estimator behind it; :mod:`.blind` the study that proves it on hidden effects.
"""
from .core import Diagnosis, DiagnosisConfig  # noqa: F401
from .signals import Signals, load, prepare  # noqa: F401
