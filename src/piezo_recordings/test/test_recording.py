# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
import numpy as np
import pytest

from piezo_recordings.recording import RecordingError, load_csv


def write(tmp_path, text, name="r.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reads_columns_in_any_order(tmp_path):
    rec = load_csv(write(tmp_path, "y,t,x,extra\n1,0,5,9\n2,0.5,6,9\n"))
    np.testing.assert_array_equal(rec.t, [0, 0.5])
    np.testing.assert_array_equal(rec.x, [5, 6])
    np.testing.assert_array_equal(rec.y, [1, 2])
    assert rec.sample_time == 0.5


@pytest.mark.parametrize("text, message", [
    ("", "empty file"),
    ("t,x\n0,1\n", "lacks column\\(s\\) y"),
    ("t,x,y\n0,1,2\n1,oops,3\n", "line 3 is not numbers in t,x,y"),
    ("t,x,y\n0,1,2\n1,nan,3\n", "line 3 has a NaN"),
    ("t,x,y\n0,1,2\n0,1,3\n", "does not strictly increase"),
    ("t,x,y\n0,1,2\n", "1 samples, need at least 2"),
])
def test_bad_files_say_why(tmp_path, text, message):
    with pytest.raises(RecordingError, match=message):
        load_csv(write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        load_csv(tmp_path / "absent.csv")
