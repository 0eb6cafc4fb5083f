# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The generated piezo_msgs types carry what the core puts in them."""
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from piezo_hysteresis.identification.qp import Status
from piezo_hysteresis import MPIWeights, paper_structure
from piezo_hysteresis.identification.identifier import IdentificationResult
from piezo_hysteresis.runtime.compensator import Database
from piezo_msgs.msg import Database as DatabaseMsg
from piezo_msgs.msg import Weights as WeightsMsg
from piezo_ros.messages import database_from_msg, database_to_msg, result_to_weights_msg, weights_from_msg


def test_weights_survive_serialisation():
    structure = paper_structure(3.0, -3.3, 3.3, 1e-3)
    w = MPIWeights.nominal(structure, 1.25)
    result = IdentificationResult(2, 7, Status.SOLVED, w, 1e-4, 3e-4, 5)
    msg = result_to_weights_msg(result, structure, WeightsMsg(), "x")
    assert WeightsMsg.STATUS_SOLVED == msg.status == 0
    back = weights_from_msg(deserialize_message(serialize_message(msg), WeightsMsg))
    assert back.structure == structure and back.max_abs_difference(w) == 0.0


def test_database_survives_serialisation():
    db = Database(1, 1000, np.linspace(-1, 1, 1000), np.linspace(-2, 2, 1000))
    msg = database_to_msg(db, DatabaseMsg(), "x", 1e-3, "V")
    back = database_from_msg(deserialize_message(serialize_message(msg), DatabaseMsg))
    assert back.first_sample_index == 1000
    np.testing.assert_array_equal(back.x, db.x)
