"""The model a velocity process obeys, read from the data: Kramers-Moyal coefficients by speed."""

import json
import os

import numpy as np

from . import _granvdf
from .dem import _python_words


def km(v, lag, lags=(1, 2, 4, 8), bins=16, groups=8, s_max=None, kernel=None, starts=None):
    """Kramers-Moyal coefficients of velocities v, an array (frames, particles, dim) sampled
    every `lag` (time units), conditioned on the speed s = |v|: the drift along the velocity
    d1_par, the diffusion along and across it d2_par, d2_perp, the fourth coefficient d4_par and
    the increments' kurtosis ratio (1 for Gaussian increments), per speed bin, at each lag
    (in sampling intervals) and extrapolated to zero lag. Increments are taken within each
    particle's series; errors come from `groups` disjoint sets of particles. With kernel=h, also
    an Epanechnikov kernel estimate of bandwidth h (in speed) about each bin's centre. With
    starts, a boolean array of one flag per frame, increments start only at the flagged frames
    (a phase of a drive, say: the speed bins' top is then taken over those frames).

    Returns a dict (the keys of the CLI's km.json) whose "lags" and "zero_lag" entries hold, per
    bin, dicts of numbers (and "kernel", with its own "lags" and "zero_lag", when asked);
    `table(r)` turns one of them into arrays."""
    flat, frames, particles, dim = _flat(v)
    return json.loads(_granvdf.infer_km(flat, frames, particles, dim, float(lag),
                                        [int(x) for x in lags], int(bins), int(groups),
                                        None if s_max is None else float(s_max),
                                        None if kernel is None else float(kernel),
                                        None if starts is None
                                        else [bool(x) for x in np.asarray(starts).ravel()]))


def model(v, lag, out, correct=False, force=False, lags=(1, 2, 4, 8), bins=16, groups=8,
          s_max=None, kernel=None):
    """km(v, ...) and the verdict on it, as `granvdf infer --model` gives for a dump: the speed
    model a(s), D(s) read off the data and the Coulomb model at the data's mean drift and noise,
    their stationary speed laws against the data's histogram, T and K of each, the chi^2 tests of
    a constant drift and noise, the Chapman-Kolmogorov test and the particles at rest. With
    correct=True the coefficients are first corrected for the finite lag by simulating the model
    at `lag`. Writes km.json, verdict.json, law.csv (and correction.json) and the figures into
    the folder `out`, which must not hold an earlier estimate unless force=True.

    Returns a dict with "km" (as km() returns), "verdict" (the keys of verdict.json) and
    "correction" (None without correct=True)."""
    flat, frames, particles, dim = _flat(v)
    try:
        text = _granvdf.infer_model(flat, frames, particles, dim, float(lag),
                                    [int(x) for x in lags], int(bins), int(groups),
                                    None if s_max is None else float(s_max),
                                    None if kernel is None else float(kernel), os.fspath(out),
                                    bool(correct), bool(force))
    except _granvdf.GranvdfError as e:
        raise _python_words(e) from None
    return json.loads(text)


def _flat(v):
    """v as a flat float64 array in C order, with frames, particles, dim."""
    a = np.asarray(v, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3:
        raise _granvdf.GranvdfError(
            f"v has shape {a.shape}: give (frames, particles, dim) or (frames, particles) for 1D")
    frames, particles, dim = a.shape
    return np.ascontiguousarray(a.ravel()), frames, particles, dim


def table(bins):
    """The bins of one lag (r["lags"][k]["bins"] or r["zero_lag"]) as a dict of numpy arrays."""
    keys = bins[0].keys() if bins else []
    return {k: np.array([b[k] if b[k] is not None else np.nan for b in bins]) for k in keys}
