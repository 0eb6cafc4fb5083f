# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The planner node: consecutive indices whatever the timer does, and a final chunk."""
import numpy as np
import pytest

from piezo_ros.testing import Capture, isolate_ros, ros_context

isolate_ros()

from rclpy.parameter import Parameter  # noqa: E402

import trajectory_planner.planner_node as planner_node  # noqa: E402
from piezo_hysteresis import ModelError  # noqa: E402


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


ros = pytest.fixture(scope="module", autouse=True)(ros_context)


@pytest.fixture
def clock(monkeypatch):
    c = FakeClock()
    monkeypatch.setattr(planner_node.time, "monotonic", c)
    return c


def make(**overrides):
    defaults = {"duration": 1.0, "chunk_size": 10, "start_when": ["desired:0"], "resume": False}
    defaults.update(overrides)
    node = planner_node.PlannerNode(parameter_overrides=[Parameter(k, value=v) for k, v in defaults.items()])
    node.publisher = Capture()
    return node


def test_late_ticks_catch_up_without_losing_samples(clock):
    node = make()
    node._tick()                      # starts the clock, publishes sample 0's chunk when due
    for dt in (0.004, 0.003, 0.028, 0.0, 0.2, 0.011, 0.9):   # irregular timer, a 28 ms and a 200 ms gap
        clock.now += dt
        node._tick()
    firsts = [m.first_sample_index for m in node.publisher]
    sizes = [len(m.values) for m in node.publisher]
    assert firsts == list(range(0, 1000, 10)) and set(sizes) == {10}
    assert node.publisher[-1].final and not any(m.final for m in node.publisher[:-1])
    assert node.done
    values = np.concatenate([m.values for m in node.publisher])
    np.testing.assert_array_equal(values, node.stream.trajectory.generate(1000))
    node.destroy_node()


def test_rate_factor_runs_faster_than_real_time(clock):
    node = make(rate_factor=10.0)
    node._tick()
    clock.now += 0.05                 # 50 ms wall = 500 samples at 10x
    node._tick()
    assert sum(len(m.values) for m in node.publisher) == 500
    node.destroy_node()


def test_waits_for_subscribers(clock):
    node = make(start_when=["desired:3"])
    clock.now += 1.0
    node._tick()
    assert not node.publisher and not node.pacer.started
    node.destroy_node()


def test_trajectory_is_seeded_and_within_the_final_states(clock):
    a, b = make(seed=5, duration=5.0), make(seed=5, duration=5.0)
    ya, yb = a.stream.chunk(0, 5000), b.stream.chunk(0, 5000)
    np.testing.assert_array_equal(ya, yb)
    assert ya.min() >= -3.0 and ya.max() <= 3.0
    a.destroy_node()
    b.destroy_node()


def test_bad_parameters_raise(clock):
    with pytest.raises(ModelError, match="min <= max"):
        make(move_time_min=2.0, move_time_max=1.0)
    with pytest.raises(ModelError, match="topic:count"):
        make(start_when=["desired"])


def _compensator_status(axis, samples):
    from diagnostic_msgs.msg import DiagnosticArray
    from piezo_ros.node_support import OK, compensator_status_name, status
    return DiagnosticArray(status=[status("something else", "", OK, "", {"samples": 999}),
                                   status(compensator_status_name(axis), "", OK, "", {"samples": samples})])


def test_a_restarted_planner_resumes_where_the_compensators_status_says(clock):
    # The compensator's live /diagnostics say it has commanded samples 0..249; the planner
    # has no other source (and no subscription to the compensator's commands).
    node = make(resume=True, max_lead=0.0)
    assert not [s for s in node.subscriptions if s.topic_name.endswith("/command")]
    node._tick()
    assert not node.publisher                        # waits for the compensator's status
    node._on_diagnostics(_compensator_status("x", 250))
    clock.now += 0.05
    node._tick()                                     # starts, its clock anchored at sample 250
    clock.now += 0.02
    node._tick()
    assert node.publisher and node.publisher[0].first_sample_index == 250
    # Once started it listens no more: without max_lead only the start needs the status.
    assert not [s for s in node.subscriptions if s.topic_name == "/diagnostics"]
    node.destroy_node()


def test_without_the_compensators_status_the_planner_starts_at_0_after_the_timeout(clock):
    node = make(resume=True, resume_timeout=3.0)
    node._tick()
    clock.now += 2.9
    node._tick()
    assert not node.publisher
    clock.now += 0.2
    node._tick()
    clock.now += 0.02
    node._tick()
    assert node.publisher and node.publisher[0].first_sample_index == 0
    node.destroy_node()


def test_the_planner_waits_for_a_compensator_further_behind_than_max_lead(clock):
    # At 10x, 0.5 s of wall time is 5000 samples; the compensator reports sample 1000 as its
    # next: with a 2 s lead nothing past sample 2999 goes out, and after the wait the clock
    # goes on from there (no burst of the samples the wait delayed).
    node = make(rate_factor=10.0, duration=10.0, max_lead=2.0, resume=False)
    node._tick()
    node._on_diagnostics(_compensator_status("x", 1000))
    clock.now += 0.5
    node._tick()
    assert node.next_index == 3000 and node.pacer.held_back == 1
    node._on_diagnostics(_compensator_status("x", 2000))
    clock.now += 0.05                 # 500 samples of wall time after the wait
    node._tick()
    assert node.next_index == 3500
    firsts = [m.first_sample_index for m in node.publisher]
    assert firsts == list(range(0, 3500, 10))
    node.destroy_node()


def test_without_max_lead_the_compensators_status_does_not_hold_the_planner(clock):
    node = make(rate_factor=10.0, duration=10.0, max_lead=0.0, resume=False)
    node._tick()
    assert not [s for s in node.subscriptions if s.topic_name == "/diagnostics"]
    clock.now += 0.5
    node._tick()
    assert node.next_index == 5000
    node.destroy_node()


def test_each_axis_planner_plays_its_own_coordinate_of_one_raster(clock):
    from piezo_hysteresis.runtime.scans import Raster
    options = dict(pattern="raster", scan_axes=["x", "y"], scan_centre=[0.0, 0.5], scan_amplitude=[2.0, 1.0],
                   line_rate=20.0, lines=4, duration=2.0, ramp_time=0.2)
    fast, slow = make(axis="x", **options), make(axis="y", **options)
    scan = Raster(("x", "y"), (0.0, 0.5), (2.0, 1.0), 1e-3, ramp_time=0.2, line_rate=20.0, lines=4)
    for node in (fast, slow):
        node._tick()
    clock.now += 2.5
    for node in (fast, slow):
        node._tick()
        values = np.concatenate([m.values for m in node.publisher])
        np.testing.assert_allclose(values, scan.values(0, 2000)[node.axis], atol=1e-12)
        node.destroy_node()


def test_a_trajectory_the_stage_cannot_follow_is_refused_before_anything_moves(clock, tmp_path):
    with pytest.raises(ModelError, match="faster than the compensator's slew limit"):
        make(pattern="raster", scan_amplitude=[4.0, 3.0], line_rate=200.0)   # 2 A f = 1600 V/s > 1333
    with pytest.raises(ModelError, match="outside the stage's range"):
        make(pattern="lissajous", scan_amplitude=[12.0, 1.0])
    with pytest.raises(ModelError, match="do not include this planner's axis"):
        make(axis="z", pattern="spiral")
    with pytest.raises(ModelError, match="needs trajectory_file"):
        make(pattern="file")
    path = tmp_path / "y.csv"
    path.write_text("t,y\n0,0\n0.001,0.5\n0.002,1\n")
    node = make(pattern="file", trajectory_file=str(path), duration=0.005)
    node._tick()
    clock.now += 0.1
    node._tick()
    np.testing.assert_allclose(np.concatenate([m.values for m in node.publisher]), [0, 0.5, 1, 1, 1])
    node.destroy_node()
