# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""One stage under several recordings: the nominal's parameters shared, its offsets not (issue 28).

A single diagnosis lets the nominal move along its own directions beside a candidate (the
simulation's surrogate weights, its gain; :mod:`.profile`), so that ordinary parameter
mismatch is not reported as missing physics. Recordings of one stage under several drives
must share those parameters: re-fitted per recording, the simulation's gain (and its weights,
which scale like a gain) would take up at each rate the attenuation a low-pass gives there,
which is exactly what tells a low-pass from a delay across rates. Here:

- :func:`calibrate_together`: the user's simulation calibrated with one gain for all
  recordings (the pooled reduced-major-axis line of :func:`.nominal.sim.calibration`), an
  offset per recording;
- :class:`SharedDirections`: the profile least squares of :class:`.profile.Profile` over all
  recordings at once, every direction shared but the constant ones (offsets, per recording),
  each recording's rows weighted by its Huber weights over its noise floor. Recordings whose
  nominals differ in kind or shape keep all their directions their own (the profiles of a
  single diagnosis, side by side).
"""
from __future__ import annotations

import math

import numpy as np

from .statistics import noise_floor


def calibrate_together(states, config):
    """The states again with their simulations calibrated by one shared gain, or as they were
    when not every nominal is the user's simulation (returns (states, gain or None)).
    """
    if any(s.nominal.raw_output is None for s in states):
        return list(states), None
    ys = [s.nominal.raw_output[s.split.train] for s in states]
    yr = [s.y[s.split.train] for s in states]
    spread_sim = sum(float(np.sum((a - a.mean()) ** 2)) for a in ys)
    spread_real = sum(float(np.sum((b - b.mean()) ** 2)) for b in yr)
    covariance = sum(float((a - a.mean()) @ (b - b.mean())) for a, b in zip(ys, yr))
    if not spread_sim > 0:
        return list(states), None
    gain = math.copysign(math.sqrt(spread_real / spread_sim), covariance or 1.0)
    out = []
    for s, a, b in zip(states, ys, yr):
        nominal = s.nominal.calibrated(gain, float(b.mean() - gain * a.mean()), s.y, s.split.train)
        noise = noise_floor(s.y[s.split.train] - nominal.prediction[s.split.train])
        state = type(s).under(s.signals, s.split, noise, nominal, config, s.phases, s.context)
        out.append(state)
    return out, gain


class SharedDirections:
    """The profile fit of several recordings with the nominal's non-constant directions shared.

    Parameters
    ----------
    states : list of RecordingState
        Under their nominals; their profiles give the rows fitted, the Huber weights and the
        training residuals, their Jacobians the directions.
    rcond : float
        Directions with a singular value below this fraction of the largest are not re-fitted.
    """

    def __init__(self, states, rcond: float = 1e-6):
        self.states = list(states)
        jacobians = [s.jacobian[:s.split.n_train][s.profile.rows] for s in self.states]
        constant = [np.all(np.ptp(j, axis=0, keepdims=True) == 0, axis=0) for j in jacobians]
        kinds = {(s.nominal.directions_kind, j.shape[1], tuple(c))
                 for s, j, c in zip(self.states, jacobians, constant)}
        self.shared = len(kinds) == 1 and len(self.states) > 1
        self.scale = [s.profile.sw / s.noise_rms for s in self.states]
        blocks, self.layout = [], []
        if self.shared:
            own = [np.flatnonzero(c) for c in constant]
            common = np.flatnonzero(~constant[0])
            n_own = sum(o.size for o in own)
            start = 0
            for i, (j, o) in enumerate(zip(jacobians, own)):
                block = np.zeros((j.shape[0], n_own + common.size))
                block[:, start:start + o.size] = j[:, o]
                block[:, n_own:] = j[:, common]
                blocks.append(block * self.scale[i][:, None])
                self.layout.append((o, np.arange(start, start + o.size), common, np.arange(n_own, n_own + common.size)))
                start += o.size
        else:
            widths = [j.shape[1] for j in jacobians]
            total, start = sum(widths), 0
            for i, (j, w) in enumerate(zip(jacobians, widths)):
                block = np.zeros((j.shape[0], total))
                block[:, start:start + w] = j
                blocks.append(block * self.scale[i][:, None])
                cols = np.arange(w)
                self.layout.append((cols, np.arange(start, start + w), cols[:0], cols[:0]))
                start += w
        a = np.vstack(blocks)
        self._col_scale = np.maximum(np.linalg.norm(a, axis=0), 1e-300)
        a = a / self._col_scale
        u, sv, vt = np.linalg.svd(a, full_matrices=False)
        keep = sv > rcond * max(float(sv[0]) if sv.size else 0.0, 1e-300)
        self.q = u[:, keep]
        self._pinv = (vt[keep].T / sv[keep]) @ u[:, keep].T
        self._bounds = np.cumsum([0] + [b.shape[0] for b in blocks])

    def _stacked(self, signatures) -> np.ndarray:
        return np.concatenate([scale * (s.profile.r - sig[s.profile.rows])
                               for s, scale, sig in zip(self.states, self.scale, signatures)])

    def _gain_column(self, signatures) -> np.ndarray | None:
        """With shared directions: the whole model (nominal + signature) as one more direction,
        its coefficient a gain shared by all recordings. The nominal's gain was calibrated on
        recordings that hold the effect (a low-pass lowers the output's spread), and its
        linearised directions move a gain only approximately: exact here, for every value
        of the effect's parameters (a variable projection).
        """
        if not self.shared:
            return None
        return np.concatenate([scale * (s.nominal.prediction[:s.split.n_train] + sig)[s.profile.rows]
                               for s, scale, sig in zip(self.states, self.scale, signatures)])

    def _solve(self, signatures):
        """(the residual, the gain's coefficient, what the directions are fitted to)."""
        e = self._stacked(signatures)
        e1 = e - self.q @ (self.q.T @ e)
        c = self._gain_column(signatures)
        if c is None:
            return e1, 0.0, e
        c1 = c - self.q @ (self.q.T @ c)
        cc = float(c1 @ c1)
        if not cc > 1e-12 * float(c @ c):
            return e1, 0.0, e
        gain = float(c1 @ e1) / cc
        return e1 - gain * c1, gain, e - gain * c

    def residual(self, signatures) -> np.ndarray:
        """The noise-normalised, weighted residual of all recordings' fitted rows with their
        signatures (each shape (n_train,)) taken off and the directions (and, shared, the gain)
        projected out.
        """
        return self._solve(signatures)[0]

    def residual_parts(self, signatures) -> list[np.ndarray]:
        """:meth:`residual` cut into the recordings' rows."""
        e = self.residual(signatures)
        return [e[a:b] for a, b in zip(self._bounds[:-1], self._bounds[1:])]

    def sse(self, signatures) -> float:
        e = self.residual(signatures)
        return float(e @ e)

    def coefficients(self, signatures) -> tuple[list[np.ndarray], float]:
        """Per recording, how far its nominal's parameters move (its own offsets, the shared
        rest), and the shared relative gain on the whole model (0 without shared directions).
        """
        _, gain, fitted = self._solve(signatures)
        d = (self._pinv @ fitted) / self._col_scale
        out = []
        for s, (own, own_at, common, common_at) in zip(self.states, self.layout):
            di = np.zeros(s.jacobian.shape[1])
            di[own] = d[own_at]
            di[common] = d[common_at]
            out.append(di)
        return out, gain

    def predict(self, signatures_full) -> list[np.ndarray]:
        """Whole-recording predictions: nominal + signature, its directions and gain re-fitted (jointly)."""
        coefficients, gain = self.coefficients([sig[:s.split.n_train] for s, sig in zip(self.states, signatures_full)])
        return [(1.0 + gain) * (s.nominal.prediction + sig) + s.jacobian @ d
                for s, sig, d in zip(self.states, signatures_full, coefficients)]
