# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The nominal models a recording is explained with before any missing physics.

Each predicts the real output from the drive and knows the directions in which its own
parameters could still move (:class:`~.protocol.Nominal`): a candidate effect is judged by
what it explains *beyond* re-fitting those, so that ordinary parameter mismatch is never
reported as missing physics.

- :class:`~.mpi.MPINominal`: the free-weight MPI identified on the training part;
- :class:`~.stage.StageNominal`: the project's stage model of the axis, re-calibrated;
- :class:`~.sim.SimNominal`: the user's simulation, calibrated by a gain and an offset;
- :func:`~.plain.plain_play_baseline`: the plain play-operator fit every verdict must beat;
- :func:`~.choice.choose_nominal`: which of them the effects are judged against.
"""
from .mpi import MPINominal  # noqa: F401
from .protocol import Nominal  # noqa: F401
from .sim import SimNominal  # noqa: F401
from .stage import StageNominal  # noqa: F401
