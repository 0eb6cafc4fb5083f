# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The semi-real blind study on recordings of other kinds than the shared one (issue 13).

    python bench/blind_proxy.py [--out DIR] [--cases 21] [--jobs 2]     (inside ``source env.sh``)

The semi-real study (``blind_real``) conceals effects in one real recording, whose drive is
one steady 1 Hz sine after a step. The recordings it will be judged on are of other kinds
(issue 12: a 10 kHz decaying sine about 3 V, a 200 Hz 1 Hz sine over 0-3.6 V, the same
with holds), so the study runs here on the Bouc-Wen recordings of ``bench/recordings.py``,
which stand for those kinds: the same generator settings, written before any fit was
looked at. They are simulations (a hysteresis family that is not the MPI, with creep,
noise and quantisation), a check of the study on other drives, not evidence from real
hardware. Prints one summary line per recording and writes each study's summary.md,
results.json and fig_study.png under DIR.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from recordings import recordings  # noqa: E402  (bench/recordings.py: the generator settings)

from piezo_diagnosis.studies import blind_real  # noqa: E402

KINDS = ("bw_10k", "bw_200", "bw_200_holds")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("out/blind-proxy"))
    parser.add_argument("--cases", type=int, default=21)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, path, _ in recordings(args.out):
        if path.stem not in KINDS:
            continue
        start = time.perf_counter()
        s = blind_real.run_study(path, args.out / path.stem, args.cases, seed=0, jobs=args.jobs)
        rows.append(f"| {name} | {s['baseline']['verdict'].split(';')[0]} | {s['names_right']}/{s['cases']} "
                    f"({s['names_right_ge_3']}/{s['judged_ge_3']} at >= 3 x) | {s['params_right']} | "
                    f"{s['named_possible'] + s['named_equivalent']} | {s['false_alarms']}/{s['cases']} | "
                    f"{time.perf_counter() - start:.0f} s |")
    print("\n| recording | untouched | names right | parameter right, of those | possible or equivalent, "
          "parameter right | false alarms | time |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
