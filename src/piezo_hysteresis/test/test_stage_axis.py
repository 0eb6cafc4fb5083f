# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The simulated axis on its command stream, without ROS (the stage node's per-axis logic)."""
import numpy as np

from piezo_hysteresis.sim.stage import DEFAULT_AXES, AxisPlant
from piezo_hysteresis.sim.stage_axis import StageAxis


def make(**options):
    held, notes = [], []
    settings = {"born_ns": 0, "stale_tolerance_ns": 500_000_000, "max_hold": 60_000, **options}
    axis = StageAxis("x", AxisPlant(DEFAULT_AXES["x"]), lambda k, v: held.append((k, v)),
                     lambda level, key, text: notes.append((level, key)), **settings)
    return axis, held, notes


def test_a_gap_is_held_reported_and_simulated():
    axis, held, notes = make()
    assert axis.command(0, np.full(10, 1.0)).shape == (10,)
    y = axis.command(50, np.full(10, 1.0))
    assert y.shape == (10,) and axis.gaps == 1 and axis.next_index == 60
    assert held == [(9, 1.0)] and ("warning", "gap") in notes
    assert axis.command(50, np.full(10, 1.0)) is None and axis.repeats == 1


def test_history_from_before_the_start_and_non_finite_commands_never_reach_the_plant():
    axis, _, notes = make(born_ns=10_000_000_000, stale_tolerance_ns=500_000_000)
    assert axis.command(0, np.ones(10), published_ns=1_000_000_000) is None and axis.stale == 1
    y = axis.command(10, np.array([1.0, np.nan, 1.0]), published_ns=10_000_000_000)
    assert np.all(np.isfinite(y)) and axis.rejected == 1 and ("error", "non-finite") in notes
    # Once live, an old stamp is no reason to refuse (clocks of other hosts).
    assert axis.command(13, np.ones(2), published_ns=1) is not None


def test_a_stop_mid_run_is_reported_once_and_the_end_of_the_run_not_at_all():
    axis, held, _ = make()
    axis.check_stopped()
    axis.command(0, np.full(10, 0.5))
    axis.check_stopped()
    axis.check_stopped()
    axis.check_stopped()
    assert held == [(9, 0.5)]
    axis.command(10, np.full(10, 0.2), final=True)
    axis.check_stopped()
    axis.check_stopped()
    assert held == [(9, 0.5)]


def test_a_restarted_axis_resumes_the_recorded_state_and_reports_the_hold(tmp_path):
    first, _, _ = make()
    first.keep_state(str(tmp_path / "x.state"), 60.0)
    first.command(0, np.linspace(0.0, 3.0, 500))            # killed: the record is never closed
    second, held, notes = make()
    second.keep_state(str(tmp_path / "x.state"), 60.0)
    assert second.next_index == 500 and held == [(499, first.last_command)] and ("warning", "resume") in notes
    first.close()
    third, held, _ = make()
    third.keep_state(str(tmp_path / "x.state"), 60.0)        # after a clean end: relaxed, nothing held
    assert third.next_index == 0 and held == []
