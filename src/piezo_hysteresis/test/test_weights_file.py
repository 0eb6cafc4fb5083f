# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Weights files: exact round trip, and one clear line for every kind of bad file."""
import numpy as np
import pytest
import yaml
from conftest import random_weights

from piezo_hysteresis import MPIWeights, range_structure
from piezo_hysteresis.runtime.weights_file import WeightsFileError, load_weights, save_weights


@pytest.fixture
def weights(rng):
    s = range_structure((0.0, 10.0), (-123.0, -74.0), 5e-3, n_play=6, n_superposition=7, n_creep=4,
                        n_eigenvalues=3, output_unit="um", offset=True)
    w = random_weights(rng, s)
    return MPIWeights(s, w.play, w.superposition * s.nominal_slope, w.creep, 0.37).validate()


def test_round_trip_is_exact(tmp_path, weights):
    path = save_weights(tmp_path / "w.yaml", weights, {"source": "test", "database_index": 7})
    back, meta = load_weights(path)
    assert back.structure == weights.structure
    for name in ("play", "superposition", "creep"):
        np.testing.assert_array_equal(getattr(back, name), getattr(weights, name))
    assert back.offset == weights.offset and meta["source"] == "test" and meta["database_index"] == 7
    assert not (tmp_path / "w.yaml.tmp").exists()


def _edit(tmp_path, weights, change):
    path = save_weights(tmp_path / "w.yaml", weights)
    doc = yaml.safe_load(path.read_text())
    change(doc)
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("change, message", [
    (lambda d: d.pop("structure"), "missing field 'structure'"),
    (lambda d: d["weights"].pop("creep"), "missing field 'creep'"),
    (lambda d: d.__setitem__("version", 99), "version 99 is not known"),
    (lambda d: d.__setitem__("format", "other"), "not a weights file"),
    (lambda d: d["weights"]["play"].__setitem__(2, float("nan")), "non-finite"),
    (lambda d: d["weights"]["play"].__setitem__(2, "a lot"), "list of numbers"),
    (lambda d: d["weights"]["play"].__setitem__(2, -1.0), "w_H2"),
    (lambda d: d["weights"]["play"].pop(), "6 values"),
    (lambda d: d["structure"].__setitem__("offset", "yes"), "true or false"),
    (lambda d: d["structure"].__setitem__("input_range", [5.0, 1.0]), "min < max"),
    (lambda d: d["weights"].__setitem__("offset", None), "finite number"),
])
def test_bad_files_say_why(tmp_path, weights, change, message):
    path = _edit(tmp_path, weights, change)
    with pytest.raises(WeightsFileError, match=message) as info:
        load_weights(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(WeightsFileError, match="no such file"):
        load_weights(tmp_path / "absent.yaml")
    (tmp_path / "bad.yaml").write_text("structure: [unclosed\n")
    with pytest.raises(WeightsFileError, match="not YAML"):
        load_weights(tmp_path / "bad.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(WeightsFileError, match="not a weights file"):
        load_weights(tmp_path / "list.yaml")
