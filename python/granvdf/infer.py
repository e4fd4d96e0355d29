"""The model a velocity process obeys, read from the data: Kramers-Moyal coefficients by speed."""

import json

import numpy as np

from . import _granvdf


def km(v, lag, lags=(1, 2, 4, 8), bins=16, groups=8, s_max=None):
    """Kramers-Moyal coefficients of velocities v, an array (frames, particles, dim) sampled
    every `lag` (time units), conditioned on the speed s = |v|: the drift along the velocity
    d1_par, the diffusion along and across it d2_par, d2_perp, the fourth coefficient d4_par and
    the increments' kurtosis ratio (1 for Gaussian increments), per speed bin, at each lag
    (in sampling intervals) and extrapolated to zero lag. Increments are taken within each
    particle's series; errors come from `groups` disjoint sets of particles.

    Returns a dict (the keys of the CLI's km.json) whose "lags" and "zero_lag" entries hold, per
    bin, dicts of numbers; `table(r)` turns one of them into arrays."""
    a = np.asarray(v, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3:
        raise _granvdf.GranvdfError(
            f"v has shape {a.shape}: give (frames, particles, dim) or (frames, particles) for 1D")
    frames, particles, dim = a.shape
    flat = np.ascontiguousarray(a.ravel())
    return json.loads(_granvdf.infer_km(flat, frames, particles, dim, float(lag),
                                        [int(x) for x in lags], int(bins), int(groups),
                                        None if s_max is None else float(s_max)))


def table(bins):
    """The bins of one lag (r["lags"][k]["bins"] or r["zero_lag"]) as a dict of numpy arrays."""
    keys = bins[0].keys() if bins else []
    return {k: np.array([b[k] if b[k] is not None else np.nan for b in bins]) for k in keys}
