# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`experiment recording` on the class of recordings real actuators give (issue 12).

    python bench/recordings.py [--out DIR]        (inside ``source env.sh``)

Writes one CSV per recording into DIR, runs ``experiment recording`` on each and prints a
markdown table: held-out NRMSE about the mean (MPI after refinement, the QP weights alone,
a plain play-operator fit), the held-out NRMSE of Eq. 10, the run time. The recordings:

- the shared 150 V / 1 Hz recording (``../shared/data``), and the same with its drive moved
  by +150 and its output scaled by 10 and moved by -100 (another amplifier, another unit);
- a Bouc-Wen actuator (not the project's model) at 200 Hz (a sine and a sine with holds
  over 0 ... 3.6 V, output in um about -100) and at 10 kHz (a decaying sine about 3 V);
- the project's unipolar stage (-1 ... 7.5 V, sensor in um with an offset) at 200 Hz, 1 kHz
  and 10 kHz.

The generator settings were written before any fit was looked at and are not tuned.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import time

import numpy as np

from piezo_experiments.experiment import main as experiment
from piezo_hysteresis.sim.bouc_wen import BoucWenActuator, decaying_sine, sine_with_holds
from piezo_hysteresis.sim.stage import UNIPOLAR_AXES, AxisPlant

SHARED = (pathlib.Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "smarthysteresis_150V_1Hz"
          / "piezo_150V_1Hz.csv")


def save(path: pathlib.Path, t, x, y) -> pathlib.Path:
    np.savetxt(path, np.column_stack([t, x, y]), delimiter=",", header="t,x,y", comments="", fmt="%.10g")
    return path


def recordings(folder: pathlib.Path):
    """(name, csv path, unit) of every recording of the study."""
    if SHARED.exists():
        yield "shared 150 V, 1 Hz, 5 kHz", SHARED, "um"
        t, x, y = np.loadtxt(SHARED, delimiter=",", skiprows=1, unpack=True)
        shifted = save(folder / "shared_shifted.csv", t, x + 150.0, 10.0 * y - 100.0)
        yield "shared, drive +150, output 10y-100", shifted, "nm"
    else:
        print(f"(the shared recording {SHARED} is absent: its rows are skipped)")
    t, x = decaying_sine(6.0, 1e-4, 10.0, 3.0, 3.0, 4.0, lead_in=0.3, rest=0.0)
    bw = BoucWenActuator(d=1.0, alpha=0.35, beta=0.25, gamma=0.05, gain=0.9, offset=0.45, noise=1e-3, quantum=1.5e-4)
    yield "Bouc-Wen 10 kHz decaying sine, V", save(folder / "bw_10k.csv", t, x, bw.response(x, 1e-4)), "V"
    bw2 = BoucWenActuator(d=14.0, alpha=5.0, beta=0.9, gamma=0.2, gain=1.0, offset=-123.0, noise=0.02, quantum=0.005)
    t, x = decaying_sine(40.0, 5e-3, 1.0, 1.8, 1.8, 1e9, lead_in=2.0, rest=0.0)
    yield "Bouc-Wen 200 Hz sine 0-3.6 V, um", save(folder / "bw_200.csv", t, x, bw2.response(x, 5e-3)), "um"
    t, x = sine_with_holds(40.0, 5e-3, 1.0, 0.0, 3.6, 0.7, lead_in=2.0)
    holds = save(folder / "bw_200_holds.csv", t, x, bw2.response(x, 5e-3, seed=1))
    yield "Bouc-Wen 200 Hz sine with holds, um", holds, "um"
    for fs, duration in ((200, 40.0), (1000, 20.0), (10000, 6.0)):
        p = dataclasses.replace(UNIPOLAR_AXES["x"], sample_time_s=1.0 / fs, sensor_offset=120.0,
                                adc_min=20.0, adc_max=220.0)
        t, x = decaying_sine(duration, 1.0 / fs, 2.0 if fs > 200 else 1.0, 3.25, 3.5, 1e9, lead_in=0.5)
        yield f"unipolar stage {fs} Hz, um", save(folder / f"stage_{fs}.csv", t, x, AxisPlant(p).run(x)[1]), "um"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/recordings"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, path, unit in recordings(args.out):
        out = args.out / (path.stem + "_fit")
        start = time.perf_counter()
        if experiment(["recording", "--csv", str(path), "--out", str(out), "--unit", unit]) != 0:
            rows.append(f"| {name} | failed | | | | |")
            continue
        seconds = time.perf_counter() - start
        r = json.loads((out / "results.json").read_text())
        h, e = r["nrmse_holdout"], r["nrmse_holdout_eq10"]
        rows.append(f"| {name} | {h['mpi']:.4f} | {h['mpi_qp']:.4f} | {h['plain_play']:.4f} | {e['mpi']:.4f} | "
                    f"{seconds:.0f} s |")
    print("\n| recording | MPI | QP weights alone | plain play | MPI, Eq. 10 | time |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
