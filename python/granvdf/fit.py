"""Weighted fits of the diffusion coefficient against the temperature."""

import json

import numpy as np

from . import _granvdf


def _vec(x):
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64).ravel())


def _fit(model, T, D, sigma_D, T_err, effective_variance, scale_by_chi2):
    te = None if T_err is None else _vec(T_err)
    r = json.loads(_granvdf.fit_law(model, _vec(T), _vec(D), _vec(sigma_D), te,
                                    bool(effective_variance), bool(scale_by_chi2)))
    r["params"] = np.array(r["params"])
    r["cov"] = np.array(r["cov"])
    r["stderr"] = np.array(r["stderr"])
    return r


def sqrt_law(T, D, sigma_D, T_err=None, effective_variance=False, scale_by_chi2=False):
    """D = a sqrt(T) + b, weighted by 1/sigma_D^2 (with effective_variance, T_err enters through
    the slope). Returns a dict: params [a, b], cov (2 x 2), stderr, chi2, dof, reduced_chi2,
    p_value, names, model. scale_by_chi2 scales cov by chi2/dof."""
    return _fit("sqrt", T, D, sigma_D, T_err, effective_variance, scale_by_chi2)


def power_law(T, D, sigma_D, T_err=None, effective_variance=False, scale_by_chi2=False):
    """D = a T^b + c by Levenberg-Marquardt from several starts; the same dict as sqrt_law with
    params [a, b, c] and a 3 x 3 cov."""
    return _fit("power", T, D, sigma_D, T_err, effective_variance, scale_by_chi2)
