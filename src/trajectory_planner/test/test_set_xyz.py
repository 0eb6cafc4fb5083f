# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The shipped 3-D set: three planners with their own coordinates move the stage between its points."""
import pathlib

import numpy as np
import pytest
import yaml

from piezo_hysteresis import ModelError
from piezo_hysteresis.runtime.trajectory import PickAndPlace, pick_and_place_3d

SET_XYZ = pathlib.Path(__file__).resolve().parents[1] / "config" / "set_xyz.yaml"


def shipped_points() -> np.ndarray:
    files = yaml.safe_load(SET_XYZ.read_text())
    return np.column_stack([files[f"/{a}/planner"]["ros__parameters"]["final_states"] for a in "xyz"])


def test_three_planners_of_the_shipped_set_move_together_between_its_points():
    points = shipped_points()
    # What each planner node builds from its own coordinates (the same seed on every axis).
    planners = {a: PickAndPlace(tuple(points[:, k]), seed=4) for k, a in enumerate("xyz")}
    y_d = np.column_stack([planners[a].generate(30_000) for a in "xyz"])
    moving = np.any(np.abs(np.diff(y_d, axis=0)) > 0, axis=1)
    # Every sample where one axis moves, all of them move (or sit at a move's end point).
    for k in range(3):
        alone = (np.abs(np.diff(y_d[:, k])) > 0) & ~np.all(np.abs(np.diff(y_d, axis=0)) > 0, axis=1)
        assert np.mean(alone) < 0.01, f"axis {'xyz'[k]} moves alone at {np.mean(alone):.1%} of the samples"
    # The dwells are the set's points.
    dwell = ~moving
    visited = {tuple(p) for p in np.round(y_d[1:][dwell], 9)}
    assert visited <= {tuple(p) for p in points} and len(visited) == points.shape[0]


def test_pick_and_place_3d_refuses_points_the_axes_cannot_follow_together():
    with pytest.raises(ModelError, match="repeat"):
        pick_and_place_3d([[0, 0, 0], [1, 0, 2], [2, 1, 1]])
    with pytest.raises(ModelError, match="not one of the points"):
        pick_and_place_3d([[0, 0, 0], [1, 2, 3]], start=[1, 1, 1])
    with pytest.raises(ModelError, match="shape"):
        pick_and_place_3d([[0, 0], [1, 2]])
    built = pick_and_place_3d(shipped_points(), seed=1)
    np.testing.assert_array_equal(built["y"].generate(5000), PickAndPlace(tuple(shipped_points()[:, 1]),
                                                                          seed=1).generate(5000))
