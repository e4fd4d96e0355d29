"""The Fokker-Planck solver against P_st, and the fits against exact data and their covariance."""

import numpy as np
import pytest

import granvdf
from granvdf import exact


def test_steady_state_on_the_line_meets_p_st():
    s, a = granvdf.fp.steady(dim=1, grid="line", cells=400)
    assert a["u"].shape == a["p"].shape == a["p_st"].shape == (401,)
    assert s["l1_error"] < 1e-6
    assert np.allclose(a["p_st"], exact.density(a["u"], dim=1))
    assert s["flatness"][0] == pytest.approx(6.0, rel=1e-3)


def test_steady_state_on_the_square_is_a_grid_with_the_exact_flatness():
    s, a = granvdf.fp.steady(dim=2, grid="cartesian", cells=128)
    n = a["u"].size
    assert a["p"].shape == (n, n) and a["p_st"].shape == (n, n)
    # isotropic: the density is symmetric under u_x <-> u_y
    assert np.allclose(a["p"], a["p"].T, rtol=1e-8, atol=1e-14)
    assert s["flatness"][0] == pytest.approx(exact.flatness(2), rel=0.02)


def test_relaxation_conserves_mass_and_reaches_the_steady_state():
    s, q = granvdf.fp.relax(dim=1, grid="line", cells=400, until=20.0, dt=0.01, every=20)
    assert np.allclose(q["fv_mass"], 1.0, atol=1e-10)
    # the spectrum of the line is continuous above the edge gamma^2/(4D): the distance decays at
    # least as fast as exp(-edge t) (times a power of t), never slower
    edge = s["continuum_edge"]
    assert edge == pytest.approx(0.25)
    assert q["l1_to_steady"][-1] < 2 * np.exp(-edge * q["t"][-1]) * q["l1_to_steady"][0]
    assert s["decay_rate"] > edge
    with pytest.raises(granvdf.GranvdfError, match=r"--dt = 0 is out of range"):
        granvdf.fp.relax(dim=1, grid="line", dt=0.0)
    with pytest.raises(granvdf.GranvdfError, match="needs --dim 1"):
        granvdf.fp.steady(dim=2, grid="line")


def test_sqrt_law_fit_is_the_weighted_least_squares_solution_with_its_covariance():
    rng = np.random.default_rng(5)
    T = np.linspace(0.5, 4.0, 9)
    sig = 0.02 + 0.01 * T
    D = 0.0744 * np.sqrt(T) - 0.0054 + sig * rng.standard_normal(T.size)
    r = granvdf.fit.sqrt_law(T, D, sig)
    X = np.column_stack([np.sqrt(T), np.ones_like(T)])
    W = np.diag(1 / sig ** 2)
    cov = np.linalg.inv(X.T @ W @ X)
    p = cov @ X.T @ W @ D
    assert np.allclose(r["params"], p, rtol=1e-9, atol=1e-12)
    assert np.allclose(r["cov"], cov, rtol=1e-9)
    assert r["dof"] == 7
    chi2 = np.sum(((D - X @ p) / sig) ** 2)
    assert r["chi2"] == pytest.approx(chi2, rel=1e-9)


def test_power_law_fit_recovers_exact_parameters():
    T = np.linspace(0.5, 5.0, 12)
    D = 0.0735 * T ** 0.452 - 0.0078
    r = granvdf.fit.power_law(T, D, np.full(T.size, 1e-4))
    assert np.allclose(r["params"], [0.0735, 0.452, -0.0078], rtol=1e-5, atol=1e-7)
    assert r["cov"].shape == (3, 3)
    with pytest.raises(granvdf.GranvdfError, match="one length"):
        granvdf.fit.sqrt_law([1, 2, 3], [1, 2], [0.1, 0.1, 0.1])
