# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""The compensator's dynamics chain with preview: y_d -> G^-1 -> Γ^-1 -> L^-1 -> limits (issue 30).

:class:`~piezo_hysteresis.model.dynamics.Dynamics` has the maths; this class is what the
compensator's streams do with it, chunk by chunk, in one index convention:

- the **core index** c of :class:`~piezo_hysteresis.runtime.compensator.FeedforwardCompensator`
  is the command's sample index k; the core inverts ``w(c + d)``, the target of the hysteresis
  d samples later, so its output ``x'(c)`` is the hysteresis input wanted at time c + d;
- the **command** ``u(c) = L^-1[x'](c)`` goes to the amplifier at time c, clipped into its
  range and slew limit (hard, after the inverse);
- the **hysteresis input** the actuator then gets at time c + d is ``L[u](c)`` (exact, also
  when u was clipped); a measurement y(k) pairs with the one of core index k - d. So the
  databases, the boundary states and the weight swaps all stay in the core index, and the
  identifier fits Γ alone, without the delay or the low-pass;
- with a resonance the measurement is ``G[Γ[...]]``: it goes into the databases through the
  same ZPETC inverse (its preview later), so that the identifier fits Γ and not G ∘ Γ (which
  the compensator would then invert on top of G^-1: measured, that made tracking worse than
  no dynamics compensation at all).

With no dynamics every step is the identity and d = 0: the compensator is what it was.
"""
from __future__ import annotations

import numpy as np

from piezo_hysteresis import _kernels
from piezo_hysteresis.model.dynamics import DriveForward, DriveInverse, Dynamics, OutputInverse
from piezo_hysteresis.physics import dynamics_of, invertible


class PreviewChain:
    """Targets for the core from y_d with its preview, and commands from the core's output.

    Parameters
    ----------
    dynamics : Dynamics
    x_limits : (float, float)
        The amplifier's input range [V].
    slew_rate : float or None
        The largest command rate [V/s].
    rest_input : float
        Where the amplifier rests before the first command [V].
    """

    def __init__(self, dynamics: Dynamics, x_limits: tuple[float, float], slew_rate: float | None,
                 rest_input: float = 0.0):
        self.dynamics = dynamics
        self.delay = dynamics.delay_samples
        self.preview = dynamics.preview
        self.h = dynamics.output_fir()
        self.x_limits = (float(x_limits[0]), float(x_limits[1]))
        rest = min(max(float(rest_input), self.x_limits[0]), self.x_limits[1])
        self.inverse = DriveInverse(dynamics, rest)
        self.forward = DriveForward(dynamics, rest)
        self.max_step = float(slew_rate) * dynamics.sample_time if slew_rate else None
        self.last_command = rest
        self.behind = dynamics.output_history
        self.previous_y: np.ndarray | None = None  # y_d(first - 1 - behind .. first - 1) of the next chunk
        self._measured_inverse: OutputInverse | None = None
        self._measured_next = 0                    # the next measured sample it expects
        self._out_next = 0                         # the index of its next filtered output
        self.short_preview = 0                     # chunks that carried less preview than needed
        self.clipped = 0                           # commands the limits changed after the inverse

    def targets(self, y_desired: np.ndarray, preview: np.ndarray) -> np.ndarray:
        """What the core inverts for the chunk's samples c = first .. first + n - 1: ``w(c + d)``,
        shape (n,), from y_d of the chunk and the samples after it (``preview``; the last
        known value is held where it is shorter than :attr:`preview`, and counted).
        """
        y = np.asarray(y_desired, dtype=np.float64)
        ahead = np.asarray(preview, dtype=np.float64)[:self.preview]
        n = y.shape[0]
        if ahead.shape[0] < self.preview:
            self.short_preview += 1
            last = ahead[-1] if ahead.size else y[-1]
            ahead = np.concatenate([ahead, np.full(self.preview - ahead.shape[0], last)])
        keep = self.behind
        before = np.full(keep, y[0]) if self.previous_y is None else self.previous_y
        full = np.concatenate([before, y, ahead])            # full[keep + m] is y_d(first + m)
        seen = np.concatenate([before, y])
        self.previous_y = seen[seen.shape[0] - keep:]
        d = self.delay
        if self.h.size == 1:
            return full[keep + d:keep + d + n]
        # w(j) = sum_i h[i] y_d(j + P - i), P the preview; for j = first + d + m the newest is full[keep + d + m + P].
        return np.convolve(full, self.h, mode="valid")[d:d + n]

    def commands(self, x_core: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, hysteresis input) for the core's output x'(c): the commands to send, clipped and
        slew-limited, and ``L[u](c)``, what the actuator's hysteresis gets d samples later.
        """
        u_free = self.inverse(x_core)
        u = np.clip(u_free, *self.x_limits)
        if self.max_step is not None and u.size:
            u, self.last_command = _kernels.slew_limit(np.ascontiguousarray(u), self.max_step, self.last_command)
        elif u.size:
            self.last_command = float(u[-1])
        self.clipped += int(np.count_nonzero(np.abs(u - u_free) > 1e-12))
        return u, self.forward(u)

    def measured(self, first: int, y: np.ndarray) -> tuple[int, np.ndarray]:
        """The measurement as the databases take it: through G^-1 (ZPETC) with a resonance, so
        that they hold Γ's output; (first index, values), its preview behind what came. A gap
        in the measurements starts the filter again there.
        """
        y = np.asarray(y, dtype=np.float64)
        if self.dynamics.output_preview == 0 or not y.size:
            return first, y
        if self._measured_inverse is None or first != self._measured_next:
            self._measured_inverse = OutputInverse(self.dynamics, float(y[0]))
            self._out_next = first
        self._measured_next = first + y.shape[0]
        out = self._measured_inverse.feed(y)
        out_first, self._out_next = self._out_next, self._out_next + out.shape[0]
        return out_first, out

    def resume(self, held: float) -> None:
        """The amplifier holds ``held`` [V] (a predecessor's last command, or a stage that held
        its input): the next commands are slew-limited from there, and the low-pass is at rest
        there.
        """
        held = min(max(float(held), self.x_limits[0]), self.x_limits[1])
        self.last_command = held
        self.forward.rest(held)

    def reset_target_history(self) -> None:
        """After a gap in y_d: the next chunk's first sample stands for the one before it."""
        self.previous_y = None


def read_dynamics(path, sample_time: float) -> Dynamics:
    """dynamics.yaml (``diagnose`` writes it; a user may write one): ``effects:`` maps effect names
    (time_delay, amplifier_bandwidth, actuator_dynamics) to their parameters as the diagnosis
    reports them. Raises ModelError for a missing or unreadable file or unknown content.
    """
    import pathlib

    import yaml

    from piezo_hysteresis._checks import ModelError
    path = pathlib.Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ModelError(f"dynamics file {path}: {exc}") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("effects", {}), dict):
        raise ModelError(f"dynamics file {path}: expected a mapping with 'effects: {{name: {{key: value}}}}'")
    return dynamics_of(doc.get("effects") or {}, sample_time)


def write_dynamics(path, effects: dict, axis: str, source: str = "") -> None:
    """dynamics.yaml with the invertible ``effects`` ({name: {key: value}}), others left out."""
    import pathlib

    import yaml
    inverted = invertible()
    kept = {name: {k: float(v) for k, v in values.items()} for name, values in effects.items() if name in inverted}
    text = ("# The dynamics around the hysteresis the diagnosis accepted, for the compensator's\n"
            "# dynamics_file (it inverts them with preview; runtime/preview.py)." + (f" From {source}." if source
                                                                                     else "") + "\n")
    pathlib.Path(path).write_text(text + yaml.safe_dump({"axis": axis, "effects": kept}, sort_keys=False))
