# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Mismatch diagnosis: where a simulation and a recording differ, which physics was left out.

ROS-free. :func:`diagnose` on files (CSV, rosbag2) or arrays returns a :class:`Report`;
``ros2 run piezo_diagnosis diagnose`` (or ``python -m piezo_diagnosis``) is the command;
:mod:`.studies` proves it on hidden effects. The steps are in :mod:`.diagnosis`, their
thresholds in :class:`DiagnosisConfig`.
"""
from piezo_recordings.recording import Recording, RecordingError  # noqa: F401

from .api import diagnose, diagnose_jointly  # noqa: F401
from .config import DiagnosisConfig  # noqa: F401
from .diagnosis import Diagnosis, run  # noqa: F401
from .report import Report  # noqa: F401
from .signals import Signals, load, prepare  # noqa: F401
