# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The stage node on hand-made command chunks."""
import numpy as np
import pytest

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

from piezo_hysteresis import ModelError  # noqa: E402
from piezo_msgs.msg import SampleChunk  # noqa: E402
from piezo_ros.messages import chunk_to_msg  # noqa: E402
from piezo_sim.stage_node import StageNode  # noqa: E402

ros = pytest.fixture(scope="module", autouse=True)(ros_context)


def make(**overrides):
    node = StageNode(parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
    for ch in node.channels.values():
        ch.publisher = Capture()
    return node


def cmd(first, values, axis="x"):
    return chunk_to_msg(SampleChunk(), axis, first, values, 1e-3)


def test_measurements_answer_commands_with_the_same_indices():
    node = make(axes=["x", "z"])
    x = node.channels["x"]
    x.on_command(cmd(0, np.full(10, 2.0)))
    x.on_command(cmd(10, np.full(10, 2.0)))
    out = x.publisher
    assert [m.first_sample_index for m in out] == [0, 10] and len(out[1].values) == 10
    y = np.array(out[1].values)
    assert 1.5 < y.mean() < 3.5          # about 20 V sensor / 15 V input times 2 V, less hysteresis
    q = node.channels["x"].core.plant.quantum
    np.testing.assert_allclose(y / q, np.round(y / q), atol=1e-9)   # quantised
    assert not node.channels["z"].publisher
    node.destroy_node()


def test_gap_is_simulated_as_held_input_and_counted():
    node = make(axes=["x"])
    ch = node.channels["x"]
    ch.held_publisher = Capture()
    ch.on_command(cmd(0, np.full(10, 1.0)))
    ch.on_command(cmd(50, np.full(10, 1.0)))
    ch.on_command(cmd(50, np.full(10, 1.0)))
    assert ch.core.gaps == 1 and ch.core.repeats == 1 and ch.core.next_index == 60
    assert [m.first_sample_index for m in ch.publisher] == [0, 50]
    # The hold is reported (last sample commanded, input held): the compensator follows it.
    assert [(m.first_sample_index, list(m.values)) for m in ch.held_publisher] == [(9, [1.0])]
    node.destroy_node()


def test_the_input_held_after_the_commands_stop_is_reported_once():
    node = make(axes=["x"])
    ch = node.channels["x"]
    ch.held_publisher = Capture()
    ch.core.check_stopped()                                       # not started: nothing held
    ch.on_command(cmd(0, np.full(10, 1.0)))
    ch.core.check_stopped()                                       # commands flowing
    assert not ch.held_publisher
    ch.core.check_stopped()
    ch.core.check_stopped()                                       # stopped: reported once
    assert [(m.first_sample_index, list(m.values)) for m in ch.held_publisher] == [(9, [1.0])]
    ch.on_command(cmd(10, np.full(10, -0.5)))
    ch.core.check_stopped()
    ch.core.check_stopped()
    assert [(m.first_sample_index, list(m.values)) for m in ch.held_publisher][-1] == (19, [-0.5])
    ch.on_command(chunk_to_msg(SampleChunk(), "x", 20, np.full(10, 0.2), 1e-3, True))
    ch.core.check_stopped()
    ch.core.check_stopped()                                       # the run ended: no stop to report
    assert len(ch.held_publisher) == 2
    node.destroy_node()


def test_non_finite_command_never_reaches_the_plant():
    node = make(axes=["x"])
    ch = node.channels["x"]
    ch.on_command(cmd(0, [1.0, float("nan"), 1.0]))
    assert ch.core.rejected == 1 and np.all(np.isfinite(ch.publisher[0].values))
    node.destroy_node()


def test_axis_parameters_are_validated():
    with pytest.raises(ModelError, match="axes"):
        make(axes=["w"])
    with pytest.raises(ModelError, match="sensor_noise"):
        make(axes=["x"], **{"x.sensor_noise": -1.0})


def test_effects_from_a_params_file_switch_on_the_optional_physics(tmp_path):
    """A sim_params.yaml as `diagnose` writes it (with --params-file) configures the plant."""
    path = tmp_path / "sim_params.yaml"
    path.write_text('stage:\n  ros__parameters:\n    axes: ["x", "y"]\n    x:\n      delay_s: 0.002\n'
                    '      resonance_hz: 150.0\n      damping_ratio: 0.3\n      saturation_limit: 6.0\n'
                    '      coupling_gain: 0.01\n      coupling_axis: "y"\n      stroke_um: 190.0\n')
    node = StageNode(cli_args=["--ros-args", "--params-file", str(path)])
    p = node.channels["x"].core.plant.params
    assert (p.delay_s, p.resonance_hz, p.damping_ratio, p.saturation_limit, p.coupling_axis, p.stroke_um) == \
        (0.002, 150.0, 0.3, 6.0, "y", 190.0)
    for ch in node.channels.values():
        ch.publisher = Capture()
    # The coupled axis x sees y's displacement: y moves, x is held at 0 V.
    node.channels["y"].on_command(cmd(0, np.full(10, 5.0), axis="y"))
    node.channels["x"].on_command(cmd(0, np.zeros(10)))
    y_um = node.channels["y"].core.last_displacement[1]
    x_v = np.array(node.channels["x"].publisher[0].values)
    np.testing.assert_allclose(x_v, 0.01 * y_um * p.sensor_gain_per_um, atol=3 * p.sensor_noise + 1e-3)
    node.destroy_node()


def test_an_invalid_effect_parameter_is_refused():
    with pytest.raises(ModelError):
        make(**{"x.delay_s": -0.001})


def test_the_unipolar_variant_from_the_shipped_parameter_file():
    """config/unipolar.yaml: -1 ... 7.5 V input, readings in um with an offset, 0 outside them."""
    from piezo_experiments.params_files import share_file
    node = StageNode(cli_args=["--ros-args", "--params-file", str(share_file("piezo_sim", "stage.yaml")),
                               "--params-file", str(share_file("piezo_ros", "unipolar.yaml"))])
    for ch in node.channels.values():
        ch.publisher = Capture()
    ch = node.channels["x"]
    p = ch.core.plant.params
    assert (p.input_min_v, p.input_max_v, p.output_unit, p.sensor_noise) == (-1.0, 7.5, "um", 0.002)
    assert ch.core.last_command == 3.25                             # rests at the working point, the range's centre
    ch.on_command(cmd(0, np.full(10, 3.25)))
    y = np.array(ch.publisher[0].values)
    np.testing.assert_allclose(y, 120.0, atol=0.02)            # the sensor offset, read in um
    ch.on_command(cmd(10, np.full(10, -5.0)))                  # clipped at -1 V: readings stay positive
    assert min(ch.publisher[1].values) > 0.0
    node.destroy_node()


def _pick_and_place(n):
    t = np.arange(n) * 1e-3
    return 3.0 * np.sin(2 * np.pi * 1.3 * t) * np.exp(-t)          # reversals of shrinking size: minor loops


def test_a_restarted_stage_resumes_the_actuator_state_and_holds_through_the_outage(tmp_path):
    """With state_file, a stage killed mid-run and started again continues from its predecessor's
    hysteresis and creep state, as a real actuator does; the outage is simulated as the input held.
    """
    state_file = str(tmp_path / "stage.{axis}.state")
    x = _pick_and_place(3000)
    killed = make(axes=["x"], state_file=state_file)
    reference = make(axes=["x"])
    for first in range(0, 3000, 100):
        killed.channels["x"].on_command(cmd(first, x[first:first + 100]))
        reference.channels["x"].on_command(cmd(first, x[first:first + 100]))
    killed.channels["x"].core.state_record = None               # SIGKILL: the record is never closed
    killed.destroy_node()
    successor = make(axes=["x"], state_file=state_file)
    ch = successor.channels["x"]
    assert ch.core.next_index == 3000 and ch.core.last_command == pytest.approx(x[-1])
    assert ch.core.held_reports == 1                             # "held since sample 2999" for the compensator
    # Commands 3000..3499 never came (the stage was down): held by both.
    ch.on_command(cmd(3500, np.full(100, 1.0)))
    reference.channels["x"].on_command(cmd(3500, np.full(100, 1.0)))
    first, y_um = ch.core.last_displacement
    ref_first, ref_um = reference.channels["x"].core.last_displacement
    assert first == ref_first == 3500 and ch.core.gaps == 1
    np.testing.assert_allclose(y_um, ref_um, rtol=0, atol=1e-9)
    # A relaxed restart (what the stage did before) is off by the loop's memory.
    relaxed = make(axes=["x"])
    relaxed.channels["x"].on_command(cmd(3500, np.full(100, 1.0)))
    assert np.max(np.abs(relaxed.channels["x"].core.last_displacement[1] - ref_um)) > 0.1
    for node in (successor, reference, relaxed):
        node.destroy_node()


def test_after_a_clean_shutdown_the_next_stage_starts_relaxed(tmp_path):
    state_file = str(tmp_path / "stage.{axis}.state")
    node = make(axes=["x"], state_file=state_file)
    node.channels["x"].on_command(cmd(0, np.full(100, 2.0)))
    node.destroy_node()                                     # closes the record: the run ended
    successor = make(axes=["x"], state_file=state_file)
    assert successor.channels["x"].core.next_index == 0
    successor.destroy_node()
    with pytest.raises(ModelError, match="axis"):
        make(axes=["x", "y"], state_file=str(tmp_path / "one.state"))


def test_a_deactivated_stage_holds_its_input_and_simulates_the_hold_on_activation():
    node = make(axes=["x"])
    ch = node.channels["x"]
    ch.on_command(cmd(0, np.full(10, 1.0)))
    node.trigger_deactivate()
    ch.on_command(cmd(10, np.full(10, 2.0)))               # not simulated: the amplifier holds 1 V
    assert ch.inactive == 1 and ch.core.next_index == 10 and len(ch.publisher) == 1
    node.trigger_activate()
    ch.on_command(cmd(20, np.full(10, 2.0)))
    assert ch.core.gaps == 1 and [m.first_sample_index for m in ch.publisher] == [0, 20]
    node.destroy_node()
