# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The loop fixture's stop rule (loop_fixture.newest_run): no loop is run."""
from loop_fixture import newest_run


def test_only_the_consecutive_databases_at_the_top_count():
    # Logged late before a pause (15, 16), then after it (34, 35): two count, not four.
    assert newest_run({12, 13, 14, 15, 16, 34, 35}, last=14) == 2
    assert newest_run({15, 16, 17, 18}, last=14) == 4
    assert newest_run({13, 14}, last=14) == 0 and newest_run(set(), last=3) == 0
