# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""`ros2 run piezo_experiments experiment`: the paper's experiments on the simulated stage, and real recordings.

``experiment paper --out DIR`` runs both trajectory sets of the paper (A {-3, 0, 3},
B {-3, -1, 0, 1, 3}) on the simulated X axis with (N_k, N_t) in {(1000, 1), (1000, 7),
(4000, 1), (4000, 7)}, uncompensated, and the identifier options that go beyond the paper.
Offline, through the same core objects as the nodes, deterministically (same seed, same
numbers). Writes DIR/results.json and DIR/fig4.png, fig5.png, fig6.png, fig_weights.png.

(``ros2 run piezo_bringup paper_via_ros CONFIG --set B --out DIR`` runs one configuration
through the ROS nodes instead and compares it with this offline run.)

``experiment recording --csv FILE --out DIR`` identifies the MPI model on the first part of
a ``t,x,y`` recording and predicts the rest, against a plain play-operator fit.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import sys
from dataclasses import asdict, dataclass, field

import numpy as np
from tqdm import tqdm

from piezo_hysteresis import RecursiveIdentifier, nrmse
from piezo_hysteresis.identification.qp import Status
from piezo_hysteresis.runtime.compensator import FROM_FILE, FeedforwardCompensator
from piezo_hysteresis.runtime.parameters import MODEL, structure_from
from piezo_hysteresis.runtime.trajectory import PickAndPlace
from piezo_hysteresis.sim.stage import Stage

from .closed_loop import LoopRecord, run_closed_loop
from .params_files import MODEL_FILE, read_parameters, variant_files, with_defaults
from piezo_hysteresis.identification.recording_fit import drive_start
from piezo_recordings.recording import RecordingError, load_csv

SETS = {"A": (-3.0, 0.0, 3.0), "B": (-3.0, -1.0, 0.0, 1.0, 3.0)}   # the paper's, in sensor volts
SAMPLE_TIME = 1e-3

#: The paper's reported NRMSE (ERRATA.md), for the results table (docs/results.md).
PAPER = {"set_A": {"Nk4000_Nt1": 0.0340, "Nk4000_Nt7": 0.0336},
         "set_B": {"Nk1000_Nt1": 0.0736, "Nk4000_Nt1": 0.0675, "Nk1000_Nt7": 0.0397}}


@dataclass(frozen=True)
class Config:
    """One identifier configuration (None database size = uncompensated)."""

    database_size: int | None
    window_size: int = 1
    forgetting_factor: float = 1.0
    weight_change_penalty: float = 0.0
    min_excitation: float = 0.0
    ridge: float = 0.0
    validation_gate: bool = False
    gate_margin: float = 0.1
    gate_history: int = 20
    note: str = ""

    def identifier(self, structure) -> RecursiveIdentifier | None:
        if self.database_size is None:
            return None
        return RecursiveIdentifier.from_params(structure, asdict(self))


PAPER_CONFIGS = {
    "uncompensated": Config(None, note="x = y_d / nominal gain throughout"),
    "Nk1000_Nt1": Config(1000, 1, note="paper"),
    "Nk1000_Nt7": Config(1000, 7, note="paper"),
    "Nk4000_Nt1": Config(4000, 1, note="paper"),
    "Nk4000_Nt7": Config(4000, 7, note="paper"),
}
#: Beyond the paper. The option values were chosen on development seeds 100-102
#: (bench/explore_options.py), never on the seed the table reports.
BEYOND_CONFIGS = {
    "Nk1000_Nt50_forget0.85": Config(1000, 50, forgetting_factor=0.85,
                                     note="exponential forgetting instead of a hard window (node default)"),
    "Nk1000_Nt1_prox0.01": Config(1000, 1, weight_change_penalty=0.01,
                                  note="one database + penalty on the weight change"),
    "Nk1000_Nt7_prox0.01": Config(1000, 7, weight_change_penalty=0.01,
                                  note="window of 7 + penalty on the weight change"),
    "Nk1000_Nt1_skip0.3": Config(1000, 1, min_excitation=0.3,
                                 note="one database, skipping databases spanning < 30 % of the range"),
    "Nk1000_Nt7_gate": Config(1000, 7, validation_gate=True,
                              note="window of 7 + validation gate (margin 10 %, 20 databases)"),
    "Nk1000_Nt50_forget0.85_gate": Config(1000, 50, forgetting_factor=0.85, validation_gate=True,
                                          note="the identifier node's shipped defaults"),
}
CONFIGS = {**PAPER_CONFIGS, **BEYOND_CONFIGS}


@dataclass(frozen=True)
class LoopSetup:
    """The compensator's settings and the model structure of one stage variant, read from
    the parameter files the nodes read (model.yaml, compensator.yaml, plus config/unipolar.yaml).
    """

    stage: str
    structure: object
    params: dict                     # the compensator node's parameters from those files

    @property
    def nominal_gain(self) -> float:
        return float(self.params["nominal_gain"])

    @property
    def x_limits(self) -> tuple:
        return float(self.params["x_min"]), float(self.params["x_max"])

    def compensator(self, database_size: int) -> FeedforwardCompensator:
        return FeedforwardCompensator.from_params(self.structure, {**self.params, "database_size": database_size})


def loop_setup(stage: str = "bipolar") -> LoopSetup:
    v = read_parameters("compensator", (("piezo_compensator", "compensator.yaml"), MODEL_FILE, *variant_files(stage)))
    model = with_defaults(MODEL, v)
    structure = structure_from({**model, "sample_time": float(v.get("sample_time", SAMPLE_TIME))})
    return LoopSetup(stage, structure, v)


def default_structure():
    return loop_setup("bipolar").structure


def trajectory(set_name: str, seed: int, duration: float, stage: str = "bipolar") -> np.ndarray:
    """The planner's trajectory of set A or B for a stage variant (its set_<x>[_unipolar].yaml)."""
    suffix = "_unipolar" if stage == "unipolar" else ""
    v = read_parameters("planner", (("trajectory_planner", "planner.yaml"),
                                    ("trajectory_planner", f"set_{set_name.lower()}{suffix}.yaml")))
    states = tuple(float(s) for s in v["final_states"])
    return PickAndPlace(states, seed=seed, sample_time=SAMPLE_TIME, start=float(v.get("start", 0.0))
                        ).generate(int(round(duration / SAMPLE_TIME)))


def run_config(config: Config, y_desired: np.ndarray, seed: int, progress=None, stage: str = "bipolar",
               initial_weights=None) -> LoopRecord:
    """One offline run: fresh stage (noise seeded by ``seed``), compensator and identifier.

    ``initial_weights`` (MPIWeights) are in effect from the first sample, as the
    compensator node's ``initial_weights`` parameter does it.
    """
    setup = loop_setup(stage)
    compensator = setup.compensator(config.database_size or 1000)
    if initial_weights is not None and config.database_size is not None:
        reason = compensator.offer_weights(initial_weights, database=FROM_FILE)
        if reason:
            raise ValueError(f"initial weights refused: {reason}")
    return run_closed_loop(y_desired, Stage(seed=seed, amplifier=stage)["x"], compensator,
                           config.identifier(setup.structure), progress=progress)


@dataclass
class RunSummary:
    nrmse: float                        # whole run, as the paper reports it
    nrmse_from_second_database: float   # from the first sample compensated by weights
    nrmse_per_database: list = field(default_factory=list)   # per 1000 samples
    failed_solves: int = 0
    gated: int = 0                                           # candidates the validation gate held back
    skipped_databases: int = 0
    weights: list = field(default_factory=list)              # identified w per database (None if none)


def summarise(config: Config, record: LoopRecord) -> RunSummary:
    n_k = config.database_size or 1000
    per_1000 = LoopRecord(record.y_desired, record.x, record.y, 1000).nrmse_per_database()
    return RunSummary(
        nrmse=record.nrmse(),
        nrmse_from_second_database=nrmse(record.y_desired[n_k:], record.y[n_k:]),
        nrmse_per_database=[None if not np.isfinite(v) else float(v) for v in per_1000],
        failed_solves=sum(r.status not in (Status.SOLVED, Status.SKIPPED, Status.GATED) for r in record.results),
        gated=sum(r.status == Status.GATED for r in record.results),
        skipped_databases=sum(r.status == Status.SKIPPED for r in record.results),
        weights=[None if r.weights is None else [float(v) for v in r.weights.vector] for r in record.results],
    )


def run_paper(out: pathlib.Path, duration: float, seed: int, configs=None) -> dict:
    configs = configs or list(CONFIGS)
    trajectories = {s: trajectory(s, seed, duration) for s in SETS}
    total = sum(t.size for t in trajectories.values()) * len(configs)
    records, summaries = {}, {}
    with tqdm(total=total, unit="sample", unit_scale=True, desc="paper experiment", disable=None) as bar:
        for set_name, y_d in trajectories.items():
            for name in configs:
                bar.set_postfix_str(f"set {set_name} {name}")
                record = run_config(CONFIGS[name], y_d, seed, progress=bar.update)
                records[(set_name, name)] = record
                summaries[(set_name, name)] = summarise(CONFIGS[name], record)
    results = {f"set_{s}": {name: summaries[(s, name)].nrmse for name in configs} for s in SETS}
    results["from_second_database"] = {f"set_{s}": {name: summaries[(s, name)].nrmse_from_second_database
                                                    for name in configs} for s in SETS}
    results["paper"] = PAPER
    setup = loop_setup("bipolar")
    results["settings"] = {"duration_s": duration, "seed": seed, "axis": "x", "sample_time_s": SAMPLE_TIME,
                           "nominal_gain": setup.nominal_gain, "x_limits_v": setup.x_limits,
                           "configs": {name: asdict(CONFIGS[name]) for name in configs}}
    results["details"] = {f"set_{s}": {name: asdict(summaries[(s, name)]) for name in configs} for s in SETS}
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1))
    from .figures import paper_figures
    paper_figures(records, out)
    return results


def print_table(results: dict) -> None:
    names = list(results["set_A"])
    print(f"{'configuration':24s} {'set A':>8s} {'(paper)':>8s} {'set B':>8s} {'(paper)':>8s}   from 2nd database: "
          f"A, B")
    for name in names:
        pa, pb = results["paper"]["set_A"].get(name), results["paper"]["set_B"].get(name)
        fa, fb = results["from_second_database"]["set_A"][name], results["from_second_database"]["set_B"][name]
        print(f"{name:24s} {results['set_A'][name]:8.4f} {pa if pa else '':>8} {results['set_B'][name]:8.4f} "
              f"{pb if pb else '':>8}   {fa:.4f}, {fb:.4f}")


def run_recording(csv: pathlib.Path, out: pathlib.Path, train_seconds: float | None, output_unit: str = "",
                  refine: bool = True) -> dict:
    """Identify on the first part of a recording (from the drive's switch-on), predict the rest.

    Any drive range (bipolar or unipolar), output unit and offset, sample rate and length.
    Writes results.json, recording.png and weights.yaml (the identified model).
    """
    from piezo_hysteresis import nrmse
    from piezo_hysteresis.runtime.weights_file import save_weights

    from piezo_hysteresis.identification.recording_fit import fit_mpi, fit_plain_play
    rec = load_csv(csv, min_samples=100)
    x, y = rec.x, rec.y
    lead_in = drive_start(x)
    ts = rec.sample_time
    if train_seconds is None:   # the first half of the driven part
        train_seconds = 0.5 * (len(x) - lead_in) * ts
    train_end = lead_in + int(round(train_seconds / ts))
    if train_end >= len(x) - 10 or train_end - lead_in < 100:
        raise RecordingError(f"{csv}: cannot split {len(x)} samples into training ({train_seconds:g} s from "
                             f"t = {rec.t[lead_in]:g} s) and a held-out part")
    if not np.ptp(y[lead_in:train_end]) > 0 or not np.ptp(x[lead_in:train_end]) > 0:
        raise RecordingError(f"{csv}: drive or output is constant over the training part; nothing to identify")
    held, train = slice(train_end, None), slice(lead_in, train_end)
    with tqdm(total=6 * len(x), unit="sample", unit_scale=True, desc="recording", disable=None) as bar:
        try:
            mpi = fit_mpi(x, y, lead_in, train_end, sample_time=ts, output_unit=output_unit, refine=refine,
                          progress=bar.update)
        except RuntimeError as exc:
            raise RecordingError(f"{csv}: {exc}") from None
        plain = fit_plain_play(x, y, lead_in, train_end)
        bar.update(max(0, 6 * len(x) - bar.n))
    s = mpi.weights.structure
    result = {"recording": str(csv), "samples": len(x), "sample_time_s": ts, "output_unit": output_unit,
              "train": {"t_start": float(rec.t[lead_in]), "t_end": float(rec.t[train_end])},
              "holdout": {"t_start": float(rec.t[train_end]), "t_end": float(rec.t[-1])},
              "metric": "NRMSE about the mean: ||y - y_hat|| / ||y - mean(y)|| over the part "
                        "(invariant to the output's unit and offset); *_eq10: ||y - y_hat|| / ||y|| (Eq. 10)",
              "nrmse_holdout": {"mpi": mpi.nrmse(y, held), "mpi_qp": mpi.nrmse(y, held, mpi.qp_prediction),
                                "plain_play": plain.nrmse(y, held)},
              "nrmse_train": {"mpi": mpi.nrmse(y, train), "mpi_qp": mpi.nrmse(y, train, mpi.qp_prediction),
                              "plain_play": plain.nrmse(y, train)},
              "nrmse_holdout_eq10": {"mpi": nrmse(y[held], mpi.prediction[held]),
                                     "mpi_qp": nrmse(y[held], mpi.qp_prediction[held]),
                                     "plain_play": nrmse(y[held], plain.prediction[held])},
              "model": {"input_range": list(s.input_range), "output_range": list(s.output_range),
                        "output_offset": mpi.offset, "offset_weight": mpi.weights.offset, "fit": mpi.notes,
                        "creep_eigenvalues": mpi.weights.structure.n_eigenvalues,
                        "creep_selection": {str(k): v for k, v in (mpi.creep_selection or {}).items()}},
              "weights_file": "weights.yaml"}
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(result, indent=1))
    save_weights(out / "weights.yaml", mpi.weights, {"source": f"experiment recording --csv {csv}",
                                                     "train_s": [result["train"]["t_start"], result["train"]["t_end"]],
                                                     "nrmse_holdout": result["nrmse_holdout"]["mpi"]})
    from .figures import recording_figure
    recording_figure(rec, mpi.prediction, plain.prediction, lead_in, train_end, out / "recording.png")
    return result


def _three_periods(x: np.ndarray, sample_time: float) -> float | None:
    """Three periods of a periodic drive (median spacing of upward mean-crossings), or None.

    None when there are fewer than four crossings or their spacing varies by more than 10 %
    (no single period to speak of).
    """
    centred = x - x.mean()
    ups = np.flatnonzero((centred[:-1] < 0) & (centred[1:] >= 0))
    if ups.size < 4:
        return None
    spacing = np.diff(ups)
    period = float(np.median(spacing))
    if np.max(np.abs(spacing - period)) > 0.1 * period:
        return None
    return 3.0 * period * sample_time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="experiment", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="mode", required=True)
    p = sub.add_parser("paper", help="the paper's experiments on the simulated stage")
    p.add_argument("--out", type=pathlib.Path, required=True)
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--configs", nargs="+", choices=list(CONFIGS), help="subset of configurations")
    r = sub.add_parser("recording", help="identify on part of a t,x,y CSV recording, predict the rest")
    r.add_argument("--csv", type=pathlib.Path, required=True)
    r.add_argument("--out", type=pathlib.Path, required=True)
    r.add_argument("--train-seconds", type=float, help="training length after the drive starts "
                   "(default: the first half of the driven part)")
    r.add_argument("--unit", default="", help="unit of the output column y (um, nm, V, ...), for the weights file")
    r.add_argument("--no-refine", action="store_true", help="keep the QP weights (no output-error refinement)")
    args = ap.parse_args(argv)
    try:
        if args.mode == "recording":
            result = run_recording(args.csv, args.out, args.train_seconds, args.unit, not args.no_refine)
            h = result["nrmse_holdout"]
            print(f"held-out NRMSE ({result['holdout']['t_start']:.3f}-{result['holdout']['t_end']:.3f} s, about the "
                  f"mean): MPI {h['mpi']:.4f} (QP alone {h['mpi_qp']:.4f}), plain play {h['plain_play']:.4f}; "
                  f"weights in {args.out / 'weights.yaml'}")
        else:
            print_table(run_paper(args.out, args.duration, args.seed, args.configs))
            print(f"results and figures in {args.out}")
    except RecordingError as exc:
        print(f"experiment: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
