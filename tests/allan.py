"""Overlapping Allan deviation of rate samples (IEEE Std 952-1997, Annex C).

For rate samples ``y[k]`` at ``f_s`` the integrated signal is ``θ[j] = Σ_{k<j} y[k] / f_s``; for a
cluster of ``m`` samples (``τ = m/f_s``) the overlapping Allan variance is

``σ²(τ) = 1 / (2 τ² (N − 2m + 1)) · Σ_{j=0}^{N−2m} (θ[j+2m] − 2θ[j+m] + θ[j])²``

using every admissible start ``j`` (the "overlapping" estimator, with ``N + 1`` values of θ).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["allan_deviation"]


def allan_deviation(x: NDArray[np.float64], rate_hz: float, taus_s: NDArray[np.float64]) -> NDArray:
    """Overlapping Allan deviation of the rate samples ``x`` at the averaging times ``taus_s``.

    Parameters
    ----------
    x : (N,) or (N, k) array
        Rate samples (e.g. gyro rad/s, accelerometer m/s²); columns are independent channels.
    rate_hz : float
        Sample rate ``f_s``.
    taus_s : (t,) array
        Averaging times; each is rounded to ``m = round(τ f_s)`` samples.

    Returns
    -------
    (t,) or (t, k) array
        ADEV in the units of ``x``, one row per τ.

    Raises
    ------
    ValueError
        ``rate_hz`` not positive, or a τ shorter than one sample or longer than ``N/2`` samples.
    """
    if not rate_hz > 0.0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
    data = np.asarray(x, dtype=float)
    squeeze = data.ndim == 1
    if squeeze:
        data = data[:, np.newaxis]
    if data.ndim != 2:
        raise ValueError(f"x must be 1-D or 2-D, got shape {np.shape(x)}")
    n = data.shape[0]
    taus = np.atleast_1d(np.asarray(taus_s, dtype=float))
    ms = np.rint(taus * rate_hz).astype(np.int64)
    if np.any(ms < 1) or np.any(2 * ms > n - 1):
        raise ValueError(f"taus_s must lie in [1/rate, N/(2 rate)] = [{1.0 / rate_hz:g}, "
                         f"{(n - 1) / (2.0 * rate_hz):g}] s, got {taus.min():g}..{taus.max():g} s")
    # Remove the mean first: the Allan variance ignores it and θ stays small (no cancellation).
    centred = data - data.mean(axis=0)
    theta = np.zeros((n + 1, data.shape[1]))
    np.cumsum(centred, axis=0, out=theta[1:])
    theta /= rate_hz
    out = np.empty((ms.size, data.shape[1]))
    for i, m in enumerate(ms):
        d = theta[2 * m:] - 2.0 * theta[m:-m] + theta[: -2 * m]
        tau = m / rate_hz
        out[i] = np.sqrt(np.einsum("ij,ij->j", d, d) / (2.0 * tau * tau * d.shape[0]))
    return out[:, 0] if squeeze else out
