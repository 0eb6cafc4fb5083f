# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Tracking figures of a recorded run cope with samples lost on the way (NaN in the bag's track)."""
import numpy as np

from piezo_bringup.tracking_report import TrackingReport, nrmse_measured


def report_with_gap(gap: slice) -> TrackingReport:
    rng = np.random.default_rng(3)
    y_d = np.sin(np.linspace(0, 12, 3000)) * 3.0
    y = y_d + 0.01 * rng.standard_normal(y_d.shape)
    y[gap] = np.nan                                          # never measured
    return TrackingReport(y_d, y, 1.1 * y_d, 1000, 1e-3, {"/x/measured": np.arange(3000)[gap]})


def test_lost_samples_are_left_out_not_a_crash():
    report = report_with_gap(slice(300, 1000))               # the rest of database 0 lost
    per_db = report.per_database(report.y)
    assert per_db.shape == (3,) and np.all(np.isfinite(per_db))
    whole = report_with_gap(slice(0, 0))
    # Over the measured samples only: the same figure as an intact run, to noise level.
    assert abs(report.nrmse() - whole.nrmse()) < 0.2 * whole.nrmse()
    assert report.unmeasured == 700
    assert np.isclose(report.nrmse_uncompensated(1), 0.1)


def test_a_database_without_any_measurement_is_nan():
    report = report_with_gap(slice(1000, 2000))
    per_db = report.per_database(report.y)
    assert np.isnan(per_db[1]) and np.isfinite(per_db[[0, 2]]).all()
    assert np.isnan(nrmse_measured(np.zeros(5), np.ones(5)))
