# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The verdict: what is reported, and what the remaining residual says (:func:`conclude`)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import DiagnosisConfig
from .state import RecordingState
from .statistics import ljung_box_p


@dataclass(frozen=True, eq=False)
class Conclusion:
    effects: list                             # [Effect] reported
    withheld: list                            # [Effect] found but not reported (the plain fit is as good)
    final_prediction: np.ndarray              # (N,) the model reported
    plain_nrmse: float                        # held-out NRMSE of the plain play-operator fit
    residual_ratio: float                     # held-out residual rms / noise floor
    ljung_box_p: float
    verdict: str


def conclude(state: RecordingState, effects: list, possible: list[dict], finding: dict | None,
             final_prediction: np.ndarray, nominal_prediction: np.ndarray, plain_prediction: np.ndarray,
             config: DiagnosisConfig) -> Conclusion:
    """Effects are reported only when the final model beats the plain play-operator fit too;
    the verdict names them, the hysteresis-model finding, structure that remains and the
    strongest candidate the held-out part could not confirm.
    """
    ho = state.split.holdout
    plain_nrmse = state.holdout_nrmse(plain_prediction)
    final_nrmse = state.holdout_nrmse(final_prediction)
    withheld = []
    if effects and not final_nrmse < plain_nrmse:
        withheld, effects, final_prediction = effects, [], nominal_prediction
        final_nrmse = state.holdout_nrmse(final_prediction)
    res = state.y - final_prediction
    rms = float(np.sqrt(np.mean(res[ho] ** 2)))
    ratio = rms / state.noise_rms if state.noise_rms > 0 else math.inf
    lb = ljung_box_p(res[ho], decimate=max(1, int(round(0.01 / state.sample_time))))
    structured = ratio > config.structure_ratio
    parts = []
    if effects:
        parts.append("mismatch: " + ", ".join(e.name for e in effects))
    if finding:
        parts.append("hysteresis model: " + finding["explanation"])
    if withheld:
        parts.append("effects not reported (" + ", ".join(e.name for e in withheld) + "): the final "
                     f"model does not beat the plain play-operator fit (held-out {final_nrmse:.4g} vs "
                     f"{plain_nrmse:.4g})")
    if not parts:
        parts.append("structured residual that no candidate explains" if structured else "no significant mismatch")
    elif structured:
        parts.append("structure remains that no candidate explains")
    if possible:
        top = possible[0]
        params = ", ".join(f"{k} {v:.4g}" for k, v in top["params"].items() if not isinstance(v, str))
        parts.append(f"possible, not confirmed: {top['name']} ({params}) explains the training part "
                     f"({100 * top['train_nrmse_fall']:.1f} % lower) but the held-out part cannot tell it apart"
                     + (f"; likewise {', '.join(u['name'] for u in possible[1:])}" if len(possible) > 1 else ""))
    return Conclusion(effects, withheld, final_prediction, plain_nrmse, ratio, lb, "; ".join(parts))
