# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator node's callbacks on hand-made messages (no processes, no spinning)."""
import numpy as np
import pytest

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

from piezo_compensator.compensator_node import CompensatorNode  # noqa: E402
from piezo_hysteresis import ModelError, MPIWeights  # noqa: E402
from piezo_hysteresis.identification.identifier import IdentificationResult  # noqa: E402
from piezo_hysteresis.identification.qp import Status  # noqa: E402
from piezo_hysteresis.runtime.parameters import MODEL, structure_from  # noqa: E402
from piezo_msgs.msg import SampleChunk, Weights  # noqa: E402
from piezo_ros.messages import chunk_to_msg, result_to_weights_msg  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


@pytest.fixture
def node():
    n = CompensatorNode(parameter_overrides=[Parameter("database_size", value=100), Parameter("slew_rate", value=1e6),
                                             Parameter("x_min", value=-2.0), Parameter("x_max", value=2.0)])
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    yield n
    n.destroy_node()


def chunk(first, values, final=False):
    return chunk_to_msg(SampleChunk(), "x", first, values, 1e-3, final)


def default_structure():
    return structure_from({**{s.name: s.default for s in MODEL}, "sample_time": 1e-3})


def weights_msg(weights, index=0):
    return result_to_weights_msg(IdentificationResult(index, 1, Status.SOLVED, weights, 0.0, 0.0, 1),
                                 weights.structure, Weights(), "x")


def test_commands_keep_the_sample_indices_and_follow_the_nominal_gain(node):
    node.on_desired(chunk(0, [0.0, 0.4, 0.8]))
    node.on_desired(chunk(3, [1.2, 1.6], final=True))
    first, second = node.command_pub
    assert (first.first_sample_index, second.first_sample_index) == (0, 3)
    assert second.final and not first.final
    np.testing.assert_allclose(list(first.values) + list(second.values),
                               np.array([0.0, 0.4, 0.8, 1.2, 1.6]) / (4.0 / 3.0))


def test_commands_stay_within_limits_and_nan_is_held(node):
    node.on_desired(chunk(0, [1.0, 10.0, float("nan"), -10.0, float("inf")]))
    x = np.array(node.command_pub[0].values)
    assert np.all(np.isfinite(x)) and x.min() >= -2.0 and x.max() <= 2.0
    assert x[2] == x[1] == 2.0 and x[4] == x[3] == -2.0
    assert node.core.held_samples == 2


def test_measurements_become_databases_of_n_k_samples(node):
    for first in range(0, 250, 10):
        node.on_desired(chunk(first, np.full(10, 0.5)))
        node.on_measured(chunk(first, np.full(10, 0.49)))
    assert [d.database_index for d in node.database_pub] == [0, 1]
    db = node.database_pub[1]
    assert db.first_sample_index == 100 and len(db.x) == len(db.y) == 100
    np.testing.assert_allclose(db.x, 0.5 / (4.0 / 3.0))


def test_measurement_without_command_is_not_used(node):
    node.on_measured(chunk(0, np.zeros(10)))
    assert node.streams.history.unpaired == 1 and not node.database_pub


def test_valid_weights_are_swapped_in_at_their_sample(node):
    # Weights of database 0 (samples 0..99) take effect weights_delay = 100 samples after it.
    w = MPIWeights.nominal(default_structure(), 1.0)
    node.on_desired(chunk(0, np.zeros(150)))
    node.on_weights(weights_msg(w))
    assert node.core.queued_weights_at == 200 and not node.core.compensating
    node.on_desired(chunk(150, np.full(51, 1.5)))
    assert node.core.compensating and node.streams.rejected_weights == 0
    values = node.command_pub[-1].values
    assert values[49] == pytest.approx(1.5 / (4.0 / 3.0)) and values[50] == pytest.approx(1.5)


@pytest.mark.parametrize("corrupt, reason", [
    (lambda m: setattr(m, "play_thresholds", list(m.play_thresholds)[:-1] + [99.0]), "structure"),
    (lambda m: setattr(m, "creep_weights", [float("nan")] * len(m.creep_weights)), "non-finite"),
    (lambda m: setattr(m, "play_weights", [1.0, -0.5] + list(m.play_weights)[2:]), "constraints"),
    (lambda m: setattr(m, "status", Weights.STATUS_MAX_ITER), "status 1"),
])
def test_bad_weights_are_rejected_and_the_old_ones_kept(node, corrupt, reason):
    msg = weights_msg(MPIWeights.nominal(default_structure(), 1.0))
    corrupt(msg)
    node.on_weights(msg)
    assert not node.core.compensating and node.streams.rejected_weights == 1
    assert reason in node.streams.last_rejection
    node.publish_diagnostics()
    status = node.diagnostics_pub[-1].status[0]
    assert status.level == status.WARN and "rejected" in status.message


def test_bad_parameters_raise():
    with pytest.raises(ModelError, match="x_min"):
        CompensatorNode(parameter_overrides=[Parameter("x_min", value=3.0), Parameter("x_max", value=1.0)])
    with pytest.raises(ModelError, match="must be odd"):
        CompensatorNode(parameter_overrides=[Parameter("model.n_superposition", value=4)])


def test_replayed_chunks_are_ignored(node):
    node.on_desired(chunk(0, [0.1] * 10))
    node.on_desired(chunk(10, [0.2] * 10))
    node.on_desired(chunk(0, [9.9] * 10))          # history replayed by transient_local
    assert len(node.command_pub) == 2 and node.streams.repeated_chunks == 1 and node.streams.desired_gaps == 0


def test_slew_rate_is_retunable_while_running(node):
    node.on_desired(chunk(0, [0.0, 0.0]))
    result, = node.set_parameters([Parameter("slew_rate", value=100.0)])     # 0.1 V per sample at 1 kHz
    assert result.successful
    node.on_desired(chunk(2, [1.0, 1.0, 1.0]))
    np.testing.assert_allclose(node.command_pub[-1].values, [0.1, 0.2, 0.3])
    refused, = node.set_parameters([Parameter("slew_rate", value=-1.0)])
    assert not refused.successful and "slew_rate" in refused.reason
    fixed, = node.set_parameters([Parameter("x_max", value=9.0)])
    assert not fixed.successful and node.core.inverse.x_limits[1] == 2.0


def test_slew_rate_limits_every_step():
    n = CompensatorNode(parameter_overrides=[Parameter("slew_rate", value=500.0)])   # 0.5 V per sample
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    n.on_desired(chunk(0, [0.0, 3.0, 3.0, 3.0, 3.0, -3.0]))
    x = np.array(n.command_pub[0].values)
    np.testing.assert_allclose(np.diff(np.concatenate([[0.0], x])), [0.0, 0.5, 0.5, 0.5, 0.5, -0.5])
    n.destroy_node()


def test_sensor_silence_discards_the_partial_database(node, monkeypatch):
    """During silence the compensator keeps commanding (feedforward); the samples before the
    silence never end up in a database with samples after it.
    """
    import piezo_compensator.compensator_node as module
    now = [100.0]
    monkeypatch.setattr(module.time, "monotonic", lambda: now[0])
    for first in range(0, 60, 10):
        node.on_desired(chunk(first, np.full(10, 0.5)))
        node.on_measured(chunk(first, np.full(10, 0.49)))
        now[0] += 0.01
    now[0] += 2.0                                     # silence longer than measurement_timeout
    for first in range(60, 260, 10):
        node.on_desired(chunk(first, np.full(10, 0.5)))
    for first in range(60, 260, 10):
        node.on_measured(chunk(first, np.full(10, 0.49)))
        now[0] += 0.01
    assert node.streams.sensor_silences == 1
    # 0..59 dropped, never mixed with later samples; the next database starts at 100 (N_k = 100)
    assert [d.first_sample_index for d in node.database_pub] == [100]
    assert len(node.command_pub) == 26                                     # commands went on


def test_a_stage_hold_through_our_commands_is_followed(node):
    """The stage restarted: it reports the input it held since sample 39 and resumes measuring at
    120; the compensator's operator memory follows what the actuator received (held 40..119).
    """
    for first in range(0, 200, 10):
        node.on_desired(chunk(first, np.linspace(0.0, 1.5, 10) * (1 if first < 100 else -1)))
    for first in range(0, 40, 10):
        node.on_measured(chunk(first, np.full(10, 0.1)))
    held = float(node.command_pub[3].values[-1])
    node.on_held_input(chunk(39, [held]))
    assert node.streams.holds.followed == 0                      # the gap is not seen yet
    before = node.core.operator_state
    node.on_measured(chunk(120, np.full(10, 0.1)))
    assert node.streams.holds.followed == 1
    assert np.max(np.abs(node.core.operator_state.creep - before.creep)) > 1e-6
    assert node.core.last_command == node.command_pub[-1].values[-1]


def test_without_a_measurement_timeout_a_pause_keeps_the_database(monkeypatch):
    """measurement_timeout 0 (a stage whose time runs with its commands): a pause in wall time
    with contiguous sample indices loses nothing.
    """
    import piezo_compensator.compensator_node as module
    now = [100.0]
    monkeypatch.setattr(module.time, "monotonic", lambda: now[0])
    n = CompensatorNode(parameter_overrides=[Parameter("database_size", value=100),
                                             Parameter("measurement_timeout", value=0.0)])
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    for first in range(0, 200, 10):
        n.on_desired(chunk(first, np.full(10, 0.5)))
        n.on_measured(chunk(first, np.full(10, 0.49)))
        now[0] += 5.0 if first == 50 else 0.01
    assert n.streams.sensor_silences == 0
    assert [d.first_sample_index for d in n.database_pub] == [0, 100]
    n.destroy_node()


def test_restarted_compensator_gets_the_current_weights_at_once():
    """Weights are latched (transient_local): a compensator started after the identifier
    published gets them without waiting for the next database.
    """
    import time as _time

    import rclpy

    from piezo_ros import qos
    publisher_node = rclpy.create_node("weights_source")
    pub = publisher_node.create_publisher(Weights, "x/weights", qos.latched())
    pub.publish(weights_msg(MPIWeights.nominal(default_structure(), 1.0), index=5))
    late = CompensatorNode()
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(publisher_node)
    executor.add_node(late)
    deadline = _time.monotonic() + 10.0
    while not late.core.compensating and _time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    # Before its first command: in effect from the first sample on, not at database 5's point.
    assert late.streams.accepted_database == 5 and late.core.queued_weights_at is None
    assert late.core.compensating and late.core.weights_swaps == 1
    late.destroy_node()
    publisher_node.destroy_node()


def test_weights_of_older_databases_are_ignored(node):
    """A restarted identifier republishes weights of replayed databases: the newer ones stay."""
    newer = MPIWeights.nominal(default_structure(), 1.0)
    older = MPIWeights.nominal(default_structure(), 2.0)
    node.on_desired(chunk(0, np.zeros(700)))          # past database 5's apply point (600 + 100)
    node.on_weights(weights_msg(newer, index=5))
    for index in (0, 3, 5):
        node.on_weights(weights_msg(older, index=index))
    assert node.streams.stale_weights == 3 and node.streams.rejected_weights == 0
    node.on_desired(chunk(700, [1.5]))
    assert node.command_pub[-1].values[0] == pytest.approx(1.5)     # still the gain-1 weights
    node.on_weights(weights_msg(older, index=6))
    assert node.streams.accepted_database == 6


def test_a_measurement_stamped_before_the_command_sent_for_it_is_not_used(node):
    """After a restart the stage's replayed measurements answer the predecessor's commands."""
    node.on_desired(chunk(0, np.full(200, 0.5)))                 # stamped now
    replayed = chunk(0, np.full(100, 0.49))
    replayed.header.stamp.sec = 1                                 # long before our command
    node.on_measured(replayed)
    assert node.streams.history.foreign == 1 and not node.database_pub
    fresh = chunk(100, np.full(100, 0.49))
    fresh.header.stamp = node.get_clock().now().to_msg()
    node.on_measured(fresh)
    assert [d.database_index for d in node.database_pub] == [1]   # samples 100..199
    node.publish_diagnostics()
    values = {v.key: v.value for v in node.diagnostics_pub[-1].status[0].values}
    assert values["foreign_measurements"] == "1"


def handover_node(path, **overrides):
    params = [Parameter("database_size", value=100), Parameter("slew_rate", value=1e6),
              Parameter("x_min", value=-2.0), Parameter("x_max", value=2.0),
              Parameter("handover_file", value=str(path))]
    params += [Parameter(k, value=v) for k, v in overrides.items()]
    n = CompensatorNode(parameter_overrides=params)
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    return n


def test_a_compensator_killed_mid_run_is_resumed_by_its_successor(tmp_path):
    """The predecessor is never destroyed (SIGKILL): its successor continues its inverse."""
    path = tmp_path / "x.handover"
    y_d = 1.2 * np.sin(np.linspace(0.0, 9.0, 600))
    weights = MPIWeights.nominal(default_structure(), 1.25)
    killed, reference = handover_node(path), handover_node(tmp_path / "reference.handover")
    for n in (killed, reference):
        n.on_weights(weights_msg(weights, index=2))
        n.on_desired(chunk(0, y_d[:400]))
    successor = handover_node(path)
    assert successor.streams.resumed_at == -1                          # until the stage says where it stopped
    successor.on_held_input(chunk(399, [killed.core.last_command]))
    assert successor.streams.resumed_at == 400 and successor.streams.accepted_database == 2
    assert successor.core.compensating and successor.core.weights_database == 2
    successor.on_weights(weights_msg(weights, index=2))        # the identifier's latched set: not newer
    assert successor.streams.stale_weights == 1
    successor.on_desired(chunk(300, y_d[300:400]))             # replayed history: already commanded
    # 400..449 never arrived: the stage held its input through them, in both timelines.
    successor.on_desired(chunk(450, y_d[450:]))
    reference.on_desired(chunk(450, y_d[450:]))
    assert successor.streams.repeated_chunks == 1 and successor.streams.desired_gaps == 1
    np.testing.assert_allclose(successor.command_pub[-1].values, reference.command_pub[-1].values, atol=1e-12)
    successor.publish_diagnostics()
    values = {v.key: v.value for v in successor.diagnostics_pub[-1].status[0].values}
    assert values["resumed_at"] == "400"
    for n in (killed, reference, successor):
        n.destroy_node()
    assert handover_node(path).streams.resumed_at == -1                 # the successor ended cleanly


def test_a_last_chunk_that_never_reached_the_stage_is_not_taken_as_commanded(tmp_path):
    """Killed between publish and the middleware's send: the record is one chunk ahead of the stage."""
    path = tmp_path / "x.handover"
    y_d = 1.2 * np.sin(np.linspace(0.0, 9.0, 600))
    killed, reference = handover_node(path), handover_node(tmp_path / "reference.handover")
    killed.on_desired(chunk(0, y_d[:300]))
    killed.on_desired(chunk(300, y_d[300:400]))                # published, never delivered
    reference.on_desired(chunk(0, y_d[:300]))
    successor = handover_node(path)
    successor.on_held_input(chunk(99, [0.0]))                  # latched report of an earlier stop
    assert successor.streams.resumed_at == -1
    successor.on_held_input(chunk(299, [reference.core.last_command]))
    assert successor.streams.resumed_at == 300
    successor.on_desired(chunk(450, y_d[450:]))
    reference.on_desired(chunk(450, y_d[450:]))
    np.testing.assert_allclose(successor.command_pub[-1].values, reference.command_pub[-1].values, atol=1e-12)
    for n in (killed, reference, successor):
        n.destroy_node()


def test_without_the_stage_s_report_the_record_is_trusted_and_its_last_chunk_sent_again(tmp_path):
    """The handover race: killed after the record of its last chunk was written and before the
    chunk left the process, the predecessor's record is one chunk ahead of a stage that may
    not have it. Without the stage's report the successor sends that chunk again, the same
    samples and commands: a stage that had it takes it for a repeat, one that had not
    simulates it, and either way the stage ends where the record says.
    """
    path = tmp_path / "x.handover"
    killed = handover_node(path)
    killed.on_desired(chunk(0, np.full(150, 0.5)))
    killed.on_desired(chunk(150, np.linspace(0.5, 0.8, 50)))       # its record written; sent or not
    last = np.array(killed.command_pub[-1].values)
    successor = handover_node(path, handover_wait=0.0)
    successor.on_desired(chunk(250, np.full(10, 0.5)))
    assert successor.streams.resumed_at == 200 and successor.streams.desired_gaps == 1
    resent, live = successor.command_pub
    assert resent.first_sample_index == 150 and live.first_sample_index == 250
    np.testing.assert_array_equal(resent.values, last)
    # The stage's measurements of the resent samples pair with them (and precede the resume point).
    successor.on_measured(chunk(150, np.full(50, 0.6)))
    assert successor.streams.history.unpaired == 0 and not successor.database_pub
    for n in (killed, successor):
        n.destroy_node()


def test_no_command_before_the_stage_listens(node):
    node.command_pub.subscribers = 0
    node.on_desired(chunk(0, [0.1, 0.2]))
    node.on_desired(chunk(2, [0.3]))
    assert not node.command_pub
    node.publish_diagnostics()
    values = {v.key: v.value for v in node.diagnostics_pub[-1].status[0].values}
    assert values["waiting_for_stage"] == "True"
    node.command_pub.subscribers = 1
    node.peers.publisher_events().matched(None)                 # the matched event releases what waited
    assert [m.first_sample_index for m in node.command_pub] == [0, 2]
    node.on_desired(chunk(3, [0.4]))
    assert [m.first_sample_index for m in node.command_pub] == [0, 2, 3]


def test_desired_published_before_the_node_started_is_not_commanded(node):
    """A restarted compensator gets the planner's history: those samples' time has passed."""
    old = chunk(0, [0.1, 0.2])
    old.header.stamp.sec = 1                                   # long before this node started
    node.on_desired(old)
    fresh = chunk(2, [0.3])
    fresh.header.stamp = node.get_clock().now().to_msg()
    node.on_desired(fresh)
    assert node.streams.queue.stale == 1 and [m.first_sample_index for m in node.command_pub] == [2]
    node.publish_diagnostics()
    values = {v.key: v.value for v in node.diagnostics_pub[-1].status[0].values}
    assert values["stale_desired"] == "1"


def test_an_unwritable_handover_file_is_a_clear_parameter_error(tmp_path):
    with pytest.raises(ModelError, match="handover_file .* cannot be written"):
        handover_node(tmp_path)                                  # a directory, not a file


def file_node(path):
    return CompensatorNode(parameter_overrides=[Parameter("database_size", value=100),
                                                Parameter("initial_weights", value=str(path))])


def test_initial_weights_compensate_from_the_first_sample(tmp_path):
    from piezo_hysteresis.runtime.weights_file import save_weights
    w = MPIWeights.nominal(default_structure(), 1.25)
    n = file_node(save_weights(tmp_path / "w.yaml", w, {"source": "test"}))
    n.command_pub = Capture()
    try:
        assert n.core.compensating and n.streams.accepted_database == -1      # identified weights (database >= 0) win
        n.on_desired(chunk(0, [0.5, 1.0]))
        np.testing.assert_allclose(n.command_pub[0].values, np.array([0.5, 1.0]) / 1.25)
    finally:
        n.destroy_node()


def test_a_weights_file_of_another_structure_or_a_bad_file_is_a_parameter_error(tmp_path):
    from piezo_hysteresis import range_structure
    from piezo_hysteresis.runtime.weights_file import save_weights
    other = MPIWeights.nominal(range_structure((0.0, 6.0), (0.0, 10.0), 1e-3, output_unit="um", offset=True), 2.0)
    with pytest.raises(ModelError, match="initial_weights .*structure does not match"):
        file_node(save_weights(tmp_path / "other.yaml", other))
    with pytest.raises(ModelError, match="no such file"):
        file_node(tmp_path / "absent.yaml")
    (tmp_path / "v2.yaml").write_text("format: piezo_mpi_weights\nversion: 2\n")
    with pytest.raises(ModelError, match="version 2 is not known"):
        file_node(tmp_path / "v2.yaml")


def test_weights_held_back_by_the_gate_change_nothing(node):
    w = MPIWeights.nominal(default_structure(), 1.25)
    msg = weights_msg(w, index=3)
    msg.status = msg.STATUS_GATED
    node.on_weights(msg)
    assert node.streams.gated_weights == 1 and node.streams.rejected_weights == 0 and not node.core.compensating


def test_weights_wait_holds_the_sample_where_weights_are_due_until_they_arrive():
    """weights_wait > 0 (run_loop faster than real time): the ROS run is the offline computation."""
    n = CompensatorNode(parameter_overrides=[Parameter("database_size", value=100), Parameter("slew_rate", value=1e6),
                                             Parameter("weights_wait", value=30.0)])
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    try:
        for first in range(0, 260, 10):
            n.on_desired(chunk(first, np.full(10, 0.5)))
        # Database 0 (samples 0..99) has its weights due at 100 + weights_delay 100 = 200.
        assert n.command_pub[-1].first_sample_index == 190 and len(n.streams.queue.items) == 6
        n.on_weights(weights_msg(MPIWeights.nominal(default_structure(), 1.0), index=0))
        assert [m.first_sample_index for m in n.command_pub][-6:] == list(range(200, 260, 10))
        assert not n.streams.queue.items and n.streams.queue.waits == 1 and n.streams.queue.timeouts == 0
        assert n.core.weights_swaps == 1
    finally:
        n.destroy_node()


def test_weights_wait_gives_up_after_its_timeout(monkeypatch):
    import piezo_compensator.compensator_node as module
    clock = [100.0]
    monkeypatch.setattr(module.time, "monotonic", lambda: clock[0])
    n = CompensatorNode(parameter_overrides=[Parameter("database_size", value=100),
                                             Parameter("weights_wait", value=1.0)])
    n.command_pub, n.database_pub, n.diagnostics_pub = Capture(), Capture(), Capture()
    try:
        for first in range(0, 220, 10):
            n.on_desired(chunk(first, np.full(10, 0.5)))
        assert len(n.streams.queue.items) == 2
        clock[0] += 1.5                             # no weights came (the identifier is down)
        n.release_desired()                           # (the timer of weights_wait)
        assert not n.streams.queue.items and n.streams.queue.timeouts == 1
        assert n.command_pub[-1].first_sample_index == 210
    finally:
        n.destroy_node()


# ------------------------------------------------------------------ lifecycle
def test_a_deactivated_compensator_commands_nothing_and_resumes_with_the_hold(node):
    from rclpy.lifecycle import TransitionCallbackReturn
    node.on_desired(chunk(0, np.full(10, 0.5)))
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS and node.lifecycle_state == "inactive"
    node.on_desired(chunk(10, np.full(10, 0.8)))          # the amplifier holds its input
    assert len(node.command_pub) == 1 and node.inactive_desired == 1
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    node.on_desired(chunk(20, np.full(10, 0.8)))
    assert [m.first_sample_index for m in node.command_pub] == [0, 20] and node.streams.desired_gaps == 1


def test_without_autostart_the_node_waits_for_configure_and_activate():
    from rclpy.lifecycle import TransitionCallbackReturn
    n = CompensatorNode(parameter_overrides=[Parameter("autostart", value=False)])
    try:
        assert n.lifecycle_state == "unconfigured" and not hasattr(n, "core")
        assert n.trigger_configure() == TransitionCallbackReturn.SUCCESS and n.lifecycle_state == "inactive"
        n.command_pub = Capture()
        n.on_desired(chunk(0, np.full(10, 0.5)))
        assert not n.command_pub
        assert n.trigger_activate() == TransitionCallbackReturn.SUCCESS
        n.on_desired(chunk(10, np.full(10, 0.5)))
        assert [m.first_sample_index for m in n.command_pub] == [10]
        n.trigger_deactivate()
        assert n.trigger_cleanup() == TransitionCallbackReturn.FAILURE     # refused: restart the node instead
        assert n.lifecycle_state == "inactive"
    finally:
        n.destroy_node()


def test_a_bad_parameter_fails_configure_with_its_reason():
    from rclpy.lifecycle import TransitionCallbackReturn
    with pytest.raises(ModelError, match="x_min"):                          # autostart: exit code 2, as before
        CompensatorNode(parameter_overrides=[Parameter("x_min", value=3.0), Parameter("x_max", value=2.0)])
    n = CompensatorNode(parameter_overrides=[Parameter("autostart", value=False), Parameter("x_min", value=3.0),
                                             Parameter("x_max", value=2.0)])
    try:
        assert n.trigger_configure() == TransitionCallbackReturn.FAILURE and n.lifecycle_state == "unconfigured"
        assert "x_min" in str(n._failure)
    finally:
        n.destroy_node()
