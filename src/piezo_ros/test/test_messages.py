# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Core <-> message conversion on stand-in message objects (the real ones are tested in test/)."""
from types import SimpleNamespace

import numpy as np
import pytest

from piezo_hysteresis import ModelError
from piezo_hysteresis.identification.identifier import IdentificationResult
from piezo_hysteresis.identification.qp import Status
from piezo_hysteresis.runtime.compensator import Database
from piezo_hysteresis.testing import STRUCTURE, random_weights
from piezo_ros.messages import database_from_msg, database_to_msg, result_to_weights_msg, weights_from_msg


def test_weights_round_trip(rng):
    w = random_weights(rng)
    result = IdentificationResult(4, 7, Status.SOLVED, w, 1e-3, 2e-4, 3)
    msg = result_to_weights_msg(result, STRUCTURE, SimpleNamespace(), "x")
    assert msg.status == 0 and msg.database_index == 4 and msg.window_size == 7
    back = weights_from_msg(msg)
    assert back.structure == STRUCTURE
    assert back.max_abs_difference(w) == 0.0


def test_failed_result_is_not_usable_as_weights():
    result = IdentificationResult(1, 1, Status.MAX_ITER, None, float("nan"), 1e-3, 10000, "iteration limit")
    msg = result_to_weights_msg(result, STRUCTURE, SimpleNamespace(), "x")
    assert msg.status == 1 and msg.play_weights == [] and msg.cost == 0.0
    with pytest.raises(ModelError, match="status 1 \\(iteration limit\\)"):
        weights_from_msg(msg)


def test_corrupt_weights_message_is_rejected(rng):
    w = random_weights(rng)
    result = IdentificationResult(0, 1, Status.SOLVED, w, 0.0, 0.0, 1)
    msg = result_to_weights_msg(result, STRUCTURE, SimpleNamespace(), "x")
    msg.creep_weights = msg.creep_weights[:-1]
    with pytest.raises(ModelError, match="creep weights"):
        weights_from_msg(msg)
    msg.creep_weights = [float("nan")] * STRUCTURE.n_creep
    with pytest.raises(ModelError, match="non-finite"):
        weights_from_msg(msg)
    msg.play_thresholds = list(reversed(msg.play_thresholds))
    with pytest.raises(ModelError, match="play thresholds"):
        weights_from_msg(msg)


def test_database_round_trip_and_length_check():
    db = Database(3, 3000, np.arange(5.0), np.arange(5.0) * 2)
    msg = database_to_msg(db, SimpleNamespace(), "x", 1e-3, "V")
    back = database_from_msg(msg)
    assert back.index == 3 and back.first_sample_index == 3000
    np.testing.assert_array_equal(back.y, db.y)
    msg.y = msg.y[:-1]
    with pytest.raises(ModelError, match="x has 5 samples, y has 4"):
        database_from_msg(msg)


def test_database_initial_state_round_trip_and_size_check():
    S = STRUCTURE

    from piezo_hysteresis.model.state import OperatorState
    state = OperatorState(np.linspace(-1, 1, S.n_play), np.arange(S.n_creep * S.n_eigenvalues, dtype=float)
                          .reshape(S.n_creep, S.n_eigenvalues) / 10)
    msg = database_to_msg(Database(1, 100, np.zeros(3), np.zeros(3), state), SimpleNamespace(), "x", 1e-3, "V")
    back = database_from_msg(msg, S).initial_state
    np.testing.assert_array_equal(back.play, state.play)
    np.testing.assert_array_equal(back.creep, state.creep)
    assert database_from_msg(msg).initial_state is None                 # no structure: not read
    unknown = database_to_msg(Database(1, 100, np.zeros(3), np.zeros(3)), SimpleNamespace(), "x", 1e-3, "V")
    assert unknown.initial_play_state == [] and database_from_msg(unknown, S).initial_state is None
    msg.initial_creep_state = msg.initial_creep_state[:-1]
    with pytest.raises(ModelError, match="initial state has"):
        database_from_msg(msg, S)
    msg.initial_creep_state = [float("nan")] * (S.n_creep * S.n_eigenvalues)
    with pytest.raises(ModelError, match="not finite"):
        database_from_msg(msg, S)


def test_the_status_codes_are_the_weights_messages_constants():
    """Status's values are written into Weights.status as they are: they must be its STATUS_*."""
    from piezo_msgs.msg import Weights
    assert {s.name: int(s) for s in Status} == {name[len("STATUS_"):]: getattr(Weights, name)
                                                for name in dir(Weights) if name.startswith("STATUS_")}
