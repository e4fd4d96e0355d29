"""The velocity-space Fokker-Planck equation of the Coulomb-Langevin model, solved on a line
(d = 1), an isotropic radial line (d = 1..3) or the square (d = 2)."""

import json

from . import _granvdf


def _problem(dim, gamma, noise, cells, extent, grid, friction, eps, rule, external):
    ext = (float(external[0]), float(external[1]))
    return (dim, gamma, noise, cells, extent, grid, friction, eps, rule, ext)


def steady(dim=2, gamma=1.0, noise=1.0, cells=400, extent=None, grid="radial",
           friction="coulomb", eps=0.1, rule="edge-mean", external=(0.0, 0.0), flat_start=False):
    """The steady state. grid: "line" (dim 1), "radial" (dim 1-3) or "cartesian" (dim 2);
    friction: "coulomb" or "smoothed" (gamma tanh(|u|/eps)); rule: "edge-mean" or "midpoint";
    extent: half-width or outer radius (default 40 D/gamma, the square 30 D/gamma).

    Returns (summary, arrays): the summary of `granvdf fp steady` (moments, errors against P_st,
    solver cost) and u (axis nodes), p (the density: a vector, or nodes x nodes on the square
    with rows along u_x) and p_st (P_st at the nodes where it is known)."""
    text, arrays = _granvdf.fp_steady(
        _problem(dim, gamma, noise, cells, extent, grid, friction, eps, rule, external),
        bool(flat_start))
    return json.loads(text), arrays


def relax(dim=2, gamma=1.0, noise=1.0, cells=400, extent=None, grid="radial",
          friction="coulomb", eps=0.1, rule="edge-mean", external=(0.0, 0.0), until=30.0,
          dt=0.01, scheme="cn", centre=(0.0, 0.0), width=0.5, every=10):
    """Relaxation from a Gaussian of `width` at `centre` to `until`, scheme "cn" or "be".

    Returns (summary, series): the summary (decay_rate of |<|u|^2> - steady| fitted, beside the
    continuum edge gamma^2/(4D)) and the arrays t, speed2, var_x, flatness_x, mean_x, fv_mass,
    l1_to_steady, one entry per record."""
    text, arrays = _granvdf.fp_relax(
        _problem(dim, gamma, noise, cells, extent, grid, friction, eps, rule, external),
        until, dt, scheme, (float(centre[0]), float(centre[1])), width, every)
    return json.loads(text), arrays
