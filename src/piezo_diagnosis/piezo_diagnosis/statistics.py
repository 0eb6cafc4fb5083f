# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Tests on held-out residuals: whether one simulation is significantly closer to the recording."""
from __future__ import annotations

import math

import numpy as np
from scipy import signal, stats
from statsmodels.stats.diagnostic import acorr_ljungbox


def ljung_box_p(residual: np.ndarray, lags: int = 20, decimate: int = 1) -> float:
    """Ljung-Box p-value of the residual (decimated so slow structure shows at few lags)."""
    r = np.asarray(residual, dtype=np.float64)[::max(1, decimate)]
    r = r - r.mean()
    if r.size <= lags + 1 or not np.any(r):
        return 1.0
    return float(acorr_ljungbox(r, lags=[lags], return_df=True)["lb_pvalue"].iloc[0])


def noise_floor(residual: np.ndarray) -> float:
    """Sensor noise rms of a model's residual, blind to its model error: the smaller of two
    estimates that are both right for white noise and fail in different places.

    - First differences (robust: MAD): blind to slow model error, not to fast error (under a
      100 Hz drive at 1 kHz a lag's residual changes a lot from one sample to the next);
    - the median level of the residual's spectrum (Welch): blind to error in a minority of
      frequencies (the lines of a periodic drive and their harmonics, slow structure), not to
      broadband error.
    """
    r = np.asarray(residual, dtype=np.float64)
    d = np.diff(r)
    if d.size == 0:
        return 0.0
    by_differences = float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2))
    return min(by_differences, spectral_noise_floor(r))


def difference_noise_floor(y: np.ndarray, order: int = 3) -> float:
    """White-noise rms of ``y`` itself from its ``order``-th differences (robust: MAD), no model
    needed: white noise of rms sigma has differences of rms sigma sqrt(C(2 order, order)),
    while a signal sampled well above its bandwidth has differences that shrink as
    (2 pi f T_s)^order (a 190 Hz line at 10 kHz: 2e-3 of its amplitude at order 3).

    What tells a simulator's smooth output from a second real run without a surrogate, whose
    own error (a free-weight MPI under a fast multisine at 10 kHz) would read as noise.
    """
    d = np.diff(np.asarray(y, dtype=np.float64), n=order)
    if d.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(math.comb(2 * order, order)))


def spectral_noise_floor(residual: np.ndarray, segment: int = 256) -> float:
    """White-noise rms from the median of the residual's Welch spectrum (one-sided, fs = 1:
    white noise of rms sigma has the density 2 sigma^2), DC and Nyquist left out.
    """
    r = np.asarray(residual, dtype=np.float64)
    if r.size < 2 * segment:
        return math.inf
    _, density = signal.welch(r, nperseg=segment, detrend="linear")
    return float(math.sqrt(np.median(density[1:-1]) / 2.0))


def improvement_p_value(y: np.ndarray, before: np.ndarray, after: np.ndarray, noise_rms: float,
                        before_noise_rms: float = 0.0) -> float:
    """One-sided p-value of "after is closer to y than before", given the sensor noise.

    Under the null hypothesis the candidate effect is absent, so ``y = before + e`` with
    white noise e of rms sigma, and the fitted candidate only moves the prediction by
    ``delta = after - before`` (learnt from training noise). The held-out loss
    differential ``sum (y - before)^2 - (y - after)^2 = sum 2 e delta - delta^2`` then has
    mean ``-sum delta^2`` and standard deviation ``2 sigma sqrt(sum delta^2)``; the
    observed value is compared with that normal law. Residual structure that the
    candidate does not explain (a second effect) does not weaken the test, which is why it
    is preferred here to a HAC Diebold-Mariano test, which loses its power whenever
    anything else is still unexplained.

    ``before_noise_rms``: noise ``before`` carries of its own (a simulation that is a
    measurement) and ``after`` does not. Of ``delta`` a part of N before_noise_rms^2 is that
    noise, which ``after`` gains by without being any better: it is taken off the loss
    differential, and off ``sum delta^2`` where that stands for what the candidate learnt.
    """
    delta = after - before
    ss = float(delta @ delta)
    if ss == 0 or not noise_rms > 0:
        return 1.0
    own = y.shape[0] * before_noise_rms ** 2
    gain = float(np.sum((y - before) ** 2 - (y - after) ** 2)) - own
    # (that noise's own sum of squares, of spread sqrt(2 N) before_noise_rms^2, is in both terms)
    spread = math.sqrt(4.0 * noise_rms ** 2 * ss + 8.0 * y.shape[0] * before_noise_rms ** 4)
    z = (gain + max(ss - own, 0.0)) / spread
    return float(stats.norm.sf(z))


def relocated_noise_rms(own_rms: float, samples: float) -> float:
    """The ``before_noise_rms`` of :func:`improvement_p_value` for two predictions that both carry
    a measured simulation's white noise of rms ``own_rms``, one of them shifted by ``samples``
    (band-limited) against the other.

    Their difference then holds that noise relocated, of variance 2 own^2 (1 - sinc(samples))
    per sample: under "neither is better" the loss differential has mean 0, not the -sum
    delta^2 the test assumes for a delta learnt from noise. Counting half of that variance as
    the noise ``before`` carries alone gives the test that mean. Without it two candidates of a
    1 Hz drive, a 4.4-sample delay of the run and a low-pass through its surrogate, 2.7 %
    apart in held-out NRMSE (the noise of 4200 samples), differed at p = 1e-239.
    """
    return float(own_rms * math.sqrt(max(1.0 - float(np.sinc(samples)), 0.0)))


def improvement_p_value_blocks(y: np.ndarray, before: np.ndarray, after: np.ndarray, blocks: int = 10,
                               before_noise_rms: float = 0.0) -> float:
    """One-sided p-value of "after is closer to y than before", consistent over the held-out part.

    The held-out loss differential ``(y - before)^2 - (y - after)^2`` is summed over
    ``blocks`` contiguous blocks and a one-sided t-test asks whether its block mean is > 0.
    Blocks of a second or more are close to independent even when the residual is structured
    (an imperfect nominal model), so a candidate that only bends towards that structure --
    better in some blocks, worse in others -- does not pass, while a real effect improves
    nearly every block that excites it. (``before_noise_rms``: as in :func:`improvement_p_value`.)
    """
    d = (y - before) ** 2 - (y - after) ** 2 - before_noise_rms ** 2
    parts = np.array([p.sum() for p in np.array_split(d, blocks)])
    if not np.any(parts) or np.all(parts == parts[0]):
        return 1.0 if parts[0] <= 0 else 0.0
    return float(stats.ttest_1samp(parts, 0.0, alternative="greater").pvalue)
