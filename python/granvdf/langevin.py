"""Ensembles of the Coulomb-friction Langevin equation du = -gamma u/|u| dt + sqrt(2 D) dW."""

import json

from . import _granvdf


def run(dim=2, gamma=1.0, noise=1.0, dt=0.01, particles=10_000, steps=10_000, burn_in=1_000,
        scheme="strang", seed=1, noise_law="gaussian", threads=None, sample_every=1,
        hist_every=10, hist_bins=200, hist_range=12.0, corr_time=40.0, corr_lags=80,
        final_velocities=False, kick_rate=None, kick_size=None, kick_sizes=None,
        kick_noise=None):
    """Runs `particles` independent trajectories for `burn_in` + `steps` steps of `dt` with the
    scheme "em", "exact" or "strang" (the recommended one), starting from P_st.

    Returns (summary, arrays): the summary dict of `granvdf langevin run` (moments with jackknife
    errors beside the exact values, cost in steps/s and particle-steps/s) and a dict of numpy
    arrays: component_x/count/density/exact (u_x histogram), speed_x/count/density/exact, lag,
    vacf, msd and, with final_velocities=True, final_velocities of shape (particles, dim).
    `hist_range` is in units of D/gamma; `corr_time` in units of tau = D/gamma^2. The GIL is
    released while the ensemble runs; the result depends on the seed, not on `threads`.

    noise_law="kicks" replaces the Gaussian noise by Poisson kicks (Coulomb friction driven by
    kicks, exact event scheme, `noise` unused): `kick_rate` per unit time and either `kick_size`
    ("exp:MEAN" or "fixed:SIZE") or `kick_sizes`, a sample of sizes (e.g. a DEM's own jumps).
    `kick_noise` adds Gaussian noise of that strength D on top of the kicks (default none; each
    piece of a step between kicks is then a Strang step). The summary's "kicks" entry holds the
    exact results that exist (<|u|> and <|u|^3> always; in 1D with exponential sizes and no
    noise, the whole law).
    """
    text, arrays = _granvdf.langevin_run(
        dim, gamma, noise, dt, particles, steps, burn_in, scheme, seed, noise_law, threads,
        sample_every, hist_every, hist_bins, hist_range, corr_time, corr_lags,
        bool(final_velocities), kick_rate, kick_size,
        None if kick_sizes is None else [float(x) for x in kick_sizes],
        None if kick_noise is None else float(kick_noise))
    return json.loads(text), arrays
