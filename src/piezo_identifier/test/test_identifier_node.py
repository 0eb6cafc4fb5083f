# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The identifier node's callback on hand-made Database messages."""
import numpy as np
import pytest

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

from piezo_hysteresis import invert, simulate  # noqa: E402
from piezo_hysteresis.runtime.compensator import Database  # noqa: E402
from piezo_hysteresis.runtime.trajectory import PickAndPlace  # noqa: E402
from piezo_hysteresis.sim.stage import Stage  # noqa: E402
from piezo_identifier.identifier_node import IdentifierNode  # noqa: E402
from piezo_msgs.msg import Database as DatabaseMsg  # noqa: E402
from piezo_ros.messages import database_to_msg, weights_from_msg  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


@pytest.fixture
def node():
    n = IdentifierNode(parameter_overrides=[Parameter("window_size", value=3),
                                            Parameter("validation_gate", value=False)])
    n.weights_pub, n.diagnostics_pub = Capture(), Capture()
    yield n
    n.destroy_node()


@pytest.fixture(scope="module")
def stage_data():
    y_d = PickAndPlace((-3, -1, 0, 1, 3), seed=2).generate(4000)
    plant = Stage()["x"]
    x = y_d / plant.nominal_gain
    _, y = plant.run(x)
    return x, y


def db_msg(x, y, index, first):
    return database_to_msg(Database(index, first, x, y), DatabaseMsg(), "x", 1e-3, "V")


def test_each_database_publishes_valid_weights(node, stage_data):
    x, y = stage_data
    for i in range(4):
        node.on_database(db_msg(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i, i * 1000))
    assert [m.database_index for m in node.weights_pub] == [0, 1, 2, 3]
    assert [m.window_size for m in node.weights_pub] == [1, 2, 3, 3]
    last = node.weights_pub[-1]
    assert last.status == last.STATUS_SOLVED and last.solve_time > 0
    weights = weights_from_msg(last).validate()
    assert np.all(np.isfinite(invert(weights, np.linspace(-3, 3, 50))))
    y_hat, _ = simulate(weights, x)
    assert np.linalg.norm(y - y_hat) / np.linalg.norm(y) < 0.05


@pytest.mark.parametrize("corrupt, reason", [
    (lambda m: setattr(m, "y", [float("nan")] + list(m.y)[1:]), "non-finite"),
    (lambda m: setattr(m, "y", list(m.y)[:-1]), "x has 1000 samples, y has 999"),
    (lambda m: setattr(m, "sample_time", 2e-3), "sample time"),
    (lambda m: (setattr(m, "x", list(m.x)[:5]), setattr(m, "y", list(m.y)[:5])), "at least"),
])
def test_bad_database_publishes_nothing_and_says_why(node, stage_data, corrupt, reason):
    x, y = stage_data
    msg = db_msg(x[:1000], y[:1000], 0, 0)
    corrupt(msg)
    node.on_database(msg)
    assert not node.weights_pub and reason in node.streams.last_problem
    node.publish_diagnostics()
    status = node.diagnostics_pub[-1].status[0]
    assert status.level == status.WARN
    assert any(kv.key == "rejected_databases" and kv.value == "1" for kv in status.values)
    # the next good database recovers
    node.on_database(db_msg(x[1000:2000], y[1000:2000], 1, 1000))
    assert len(node.weights_pub) == 1


def test_latest_weights_are_written_every_m_databases_and_on_shutdown(stage_data, tmp_path):
    from piezo_hysteresis.runtime.weights_file import load_weights
    x, y = stage_data
    path = tmp_path / "sub" / "weights.yaml"
    n = IdentifierNode(parameter_overrides=[Parameter("window_size", value=3), Parameter("save_every", value=2),
                                            Parameter("weights_file", value=str(path))])
    n.weights_pub, n.diagnostics_pub = Capture(), Capture()
    n.on_database(db_msg(x[:1000], y[:1000], 0, 0))
    assert not path.exists()
    n.on_database(db_msg(x[1000:2000], y[1000:2000], 1, 1000))
    assert load_weights(path)[1]["database_index"] == 1
    n.on_database(db_msg(x[2000:3000], y[2000:3000], 2, 2000))
    n.destroy_node()
    weights, meta = load_weights(path)
    assert meta["database_index"] == 2
    np.testing.assert_array_equal(weights.vector, weights_from_msg(n.weights_pub[-1]).vector)


def test_the_gates_decisions_are_on_the_weights_topic(stage_data):
    """A candidate the gate holds back is published with status gated; diagnostics count it."""
    x, y = stage_data
    n = IdentifierNode(parameter_overrides=[Parameter("window_size", value=1), Parameter("gate_margin", value=0.0),
                                            Parameter("gate_history", value=4)])
    n.weights_pub, n.diagnostics_pub = Capture(), Capture()
    for i in range(3):
        n.on_database(db_msg(x[i * 1000:(i + 1) * 1000], y[i * 1000:(i + 1) * 1000], i, i * 1000))
    n.on_database(db_msg(np.full(1000, x[2999]), np.full(1000, y[2999] + 0.05), 3, 3000))
    last = n.weights_pub[-1]
    assert [m.gate for m in n.weights_pub][0] == "first" and last.gate == "rejected"
    assert last.status == last.STATUS_GATED and len(last.play_weights) and n.streams.gated == 1
    assert last.gate_candidate_cost > last.gate_in_effect_cost and last.polished and last.window_rank > 0
    n.publish_diagnostics()
    values = {kv.key: kv.value for kv in n.diagnostics_pub[-1].status[0].values}
    assert values["gated"] == "1" and values["last_gate"] == "rejected"
    n.destroy_node()


def test_retunable_options_change_the_core_and_bad_or_fixed_ones_are_refused_with_a_reason(node):
    ok, = node.set_parameters([Parameter("forgetting_factor", value=0.9)])
    assert ok.successful and node.core.forgetting_factor == 0.9
    ok, = node.set_parameters([Parameter("window_size", value=2)])
    assert ok.successful and node.core._window.maxlen == 2
    out_of_range, = node.set_parameters([Parameter("forgetting_factor", value=1.5)])
    assert not out_of_range.successful and "forgetting_factor" in out_of_range.reason
    assert node.core.forgetting_factor == 0.9 and node.get_parameter("forgetting_factor").value == 0.9
    fixed, = node.set_parameters([Parameter("eps_abs", value=1e-6)])
    assert not fixed.successful and node.get_parameter("eps_abs").value == 1e-10
    wrong_type, = node.set_parameters([Parameter("validation_gate", value="yes")])
    assert not wrong_type.successful and node.core.validation_gate is False


def test_a_deactivated_identifier_identifies_nothing_and_the_weights_in_effect_stay(node, stage_data):
    x, y = stage_data
    node.on_database(db_msg(x[:1000], y[:1000], 0, 0))
    node.trigger_deactivate()
    node.on_database(db_msg(x[1000:2000], y[1000:2000], 1, 1000))
    assert [m.database_index for m in node.weights_pub] == [0] and node.inactive_databases == 1
    node.trigger_activate()
    node.on_database(db_msg(x[2000:3000], y[2000:3000], 2, 2000))
    assert [m.database_index for m in node.weights_pub] == [0, 2]
