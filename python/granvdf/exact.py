"""Closed forms of the stationary Coulomb-Langevin law P_st(u) ~ exp(-gamma |u| / D) in d = 1, 2, 3.
The densities take scalars or arrays of any shape, like numpy ufuncs."""

import json

import numpy as np

from . import _granvdf


def _apply(what, x, dim, gamma, noise):
    a = np.asarray(x, dtype=np.float64)
    flat = np.ascontiguousarray(a.ravel())
    out = _granvdf.exact_eval(what, dim, gamma, noise, flat).reshape(a.shape)
    return float(out) if out.ndim == 0 else out


def density(speed, dim=2, gamma=1.0, noise=1.0):
    """P_st at speed |u| (normalised over d-dimensional velocity space)."""
    return _apply("density", speed, dim, gamma, noise)


def speed_pdf(s, dim=2, gamma=1.0, noise=1.0):
    """Density of the speed |u|."""
    return _apply("speed_pdf", s, dim, gamma, noise)


def speed_cdf(s, dim=2, gamma=1.0, noise=1.0):
    """P(|u| <= s)."""
    return _apply("speed_cdf", s, dim, gamma, noise)


def component_pdf(u, dim=2, gamma=1.0, noise=1.0):
    """Marginal density of one component u_x (d = 2: (a^2/pi) |u| K1(a |u|), a = gamma/D)."""
    return _apply("component_pdf", u, dim, gamma, noise)


def component_cdf(u, dim=2, gamma=1.0, noise=1.0):
    """P(u_x <= u)."""
    return _apply("component_cdf", u, dim, gamma, noise)


def moments(dim=2, gamma=1.0, noise=1.0):
    """The scalar results: var_component <u_x^2>, flatness <u_x^4>/<u_x^2>^2 = 3(d+3)/(d+1),
    speed_moments <|u|^n> (n = 1..4), component_moments <u_x^n> (n = 2, 4, 6, 8), diffusion_x
    (spatial D_x), temperature_over_mass, relaxation_time, normalisation, a = gamma/D."""
    return json.loads(_granvdf.exact_scalars(dim, gamma, noise))


def var_component(dim=2, gamma=1.0, noise=1.0):
    """<u_x^2> = (d+1) (D/gamma)^2."""
    return moments(dim, gamma, noise)["var_component"]


def flatness(dim=2):
    """<u_x^4>/<u_x^2>^2 = 3 (d+3)/(d+1), whatever gamma and D."""
    return moments(dim, 1.0, 1.0)["flatness"]


def speed_moment(n, dim=2, gamma=1.0, noise=1.0):
    """<|u|^n> for n = 1..4."""
    if n not in (1, 2, 3, 4):
        raise _granvdf.GranvdfError(f"n = {n} is out of range: must be 1, 2, 3 or 4")
    return moments(dim, gamma, noise)["speed_moments"][n - 1]


def diffusion_x(dim=2, gamma=1.0, noise=1.0):
    """The spatial diffusion coefficient of one coordinate, int <u_x(0) u_x(t)> dt."""
    return moments(dim, gamma, noise)["diffusion_x"]
