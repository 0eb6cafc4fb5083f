# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Scale-out on Dask distributed: results in input order, errors surfaced, and the batch
diagnosis of a folder giving the same reports, bit for bit, serially and on two workers.
"""
import json
import math
import pathlib

import pytest

from piezo_diagnosis import scale_out
from piezo_diagnosis import batch
from piezo_diagnosis.studies.blind import make_case, write_case
from piezo_diagnosis.cli import main as diagnose_main
from piezo_recordings.recording import RecordingError


def _slow_square(v):
    import time
    time.sleep(0.05 * (3 - v % 4))          # later items finish first on two workers
    return v * v


def _fails_on_three(v):
    if v == 3:
        raise ValueError("job 3 is bad")
    return v


@pytest.fixture(scope="module")
def scheduler():
    """A running two-worker cluster, reached by address as a user's own cluster would be (`--scheduler`);
    the local cluster that `--jobs N` starts is what the blind subsets (test_blind.py) run on.
    """
    import logging

    from distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None,
                      silence_logs=logging.WARNING) as cluster:
        yield cluster.scheduler_address


def test_results_come_back_in_input_order_from_the_cluster_and_serially(scheduler):
    items = list(range(8))
    assert scale_out.map_in_order(_slow_square, items, scheduler=scheduler, progress=False) == [v * v for v in items]
    assert scale_out.map_in_order(_slow_square, items, workers=0, progress=False) == [v * v for v in items]


def test_a_job_that_raises_stops_the_run_with_its_error(scheduler):
    with pytest.raises(ValueError, match="job 3 is bad"):
        scale_out.map_in_order(_fails_on_three, range(6), scheduler=scheduler, progress=False)


def test_jobs_must_not_be_negative(capsys):
    with pytest.raises(SystemExit):
        diagnose_main(["--batch", "/nonexistent", "--out", "/tmp/x", "--jobs", "-1"])
    assert "--jobs -1" in capsys.readouterr().err


def _touch(path: pathlib.Path, text: str = "t,x,y\n") -> pathlib.Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_which_files_are_recordings_and_which_simulations(tmp_path):
    _touch(tmp_path / "a" / "real.csv"), _touch(tmp_path / "a" / "sim.csv"), _touch(tmp_path / "a" / "truth.json")
    _touch(tmp_path / "b" / "run1.csv"), _touch(tmp_path / "b" / "run1.sim.csv"), _touch(tmp_path / "b" / "run2.csv")
    _touch(tmp_path / "bags" / "loop" / "metadata.yaml")                   # a bag: not searched into
    _touch(tmp_path / "bags" / "loop" / "inner.csv")
    _touch(tmp_path / "bags" / "split" / "part_000" / "metadata.yaml")     # a split recording
    _touch(tmp_path / "bags" / "loop" / "loop_0.db3")                     # its storage file: part of it
    _touch(tmp_path / "files" / "run3.db3"), _touch(tmp_path / "files" / "run3.sim.db3")   # lone storage files
    _touch(tmp_path / "files" / "run4.mcap")
    _touch(tmp_path / "out" / "earlier" / "real.csv")                      # the batch's own output
    found = [(str(r.relative_to(tmp_path)), s and str(s.relative_to(tmp_path)))
             for r, s in batch.find_recordings(tmp_path, skip=tmp_path / "out")]
    assert found == [("a/real.csv", "a/sim.csv"), ("b/run1.csv", "b/run1.sim.csv"), ("b/run2.csv", None),
                     ("bags/loop", None), ("bags/split", None), ("files/run3.db3", "files/run3.sim.db3"),
                     ("files/run4.mcap", None)]


def test_an_empty_or_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(RecordingError, match="no recording in it"):
        batch.find_recordings(tmp_path)
    with pytest.raises(RecordingError, match="not a directory"):
        batch.find_recordings(tmp_path / "missing")
    assert diagnose_main(["--batch", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2


def test_batch_serial_and_on_two_workers_bit_for_bit(tmp_path, scheduler):
    folder = tmp_path / "recordings"
    # A recording with a concealed slew-rate limit and its simulation (own family, seed 3), and
    # a file too short to use: two jobs for the two workers.
    write_case(make_case("slew_rate_limit", 0, 3, 10.0, "own"), folder / "case4")
    _touch(folder / "broken" / "short.csv", "t,x,y\n0,0,0\n0.001,1,1\n")
    reports = {}
    for where in ("serial", "cluster"):
        out = tmp_path / where
        rc = diagnose_main(["--batch", str(folder), "--out", str(out), "--no-figures", "--quiet"]
                           + (["--jobs", "0"] if where == "serial" else ["--scheduler", scheduler]))
        assert rc == 2                          # the short file is unusable, the others diagnosed
        rows = json.loads((out / "summary.json").read_text())["rows"]
        assert [r["recording"] for r in rows] == ["broken/short.csv", "case4/real.csv"]
        assert "too short" in rows[0]["error"] and rows[1]["sim"] == "case4/sim.csv"
        assert math.isfinite(rows[1]["nrmse_final"]) and rows[1]["effects"]
        reports[where] = [json.loads((out / r["report"] / "report.json").read_text()) for r in rows[1:]]
        reports[where].append(rows)
        assert "unusable" in (out / "summary.md").read_text()
    # Same numbers to the last bit (json keeps every digit of a float), timings apart.
    assert scale_out.without_timings(reports["serial"]) == scale_out.without_timings(reports["cluster"])


def test_a_diagnosis_that_fails_is_a_row_and_the_batch_goes_on(tmp_path, monkeypatch):
    from types import SimpleNamespace
    for name in ("a", "b"):
        _touch(tmp_path / "in" / f"{name}.csv")

    def diagnose(real, sim=None, **kwargs):
        if real.name == "a.csv":
            raise RuntimeError("identification failed for every number of creep eigenvalues")
        return SimpleNamespace(to_dict=lambda: {
            "verdict": "no mismatch", "effects": [], "unconfirmed": [], "nominal": {"name": "n", "nrmse_holdout": 0.1},
            "final": {"nrmse_holdout": 0.1}, "baseline": {"plain_play_nrmse_holdout": 0.2}, "noise_rms": 0.01,
            "elapsed_s": 1.0})

    monkeypatch.setattr(batch, "diagnose", diagnose)
    rows = batch.run_batch(tmp_path / "in", tmp_path / "out", jobs=0, progress=False)
    assert rows[0]["error"] == ("the diagnosis failed: RuntimeError: identification failed for every number of "
                                "creep eigenvalues")
    assert rows[1]["verdict"] == "no mismatch" and "error" not in rows[1]
