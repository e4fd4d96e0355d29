"""The Langevin ensembles against the closed forms, within their standard errors (fixed seeds)."""

import math

import numpy as np
import pytest

import granvdf
from granvdf import exact


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_ensemble_moments_meet_the_exact_ones_within_four_standard_errors(dim):
    s, _ = granvdf.langevin.run(dim=dim, particles=40_000, steps=4_000, burn_in=500, dt=0.01,
                                seed=7, corr_lags=0)
    m = exact.moments(dim)
    assert s["flatness_exact"] == pytest.approx(m["flatness"])
    assert m["flatness"] == pytest.approx(3 * (dim + 3) / (dim + 1))
    assert abs(s["var_component"] - m["var_component"]) < 4 * s["var_component_err"]
    assert abs(s["flatness"] - m["flatness"]) < 4 * s["flatness_err"]
    # the cost is reported both ways
    assert s["particle_steps_per_second"] > 0 and s["steps_per_second"] > 0


def test_histogram_and_final_velocities_follow_the_exact_marginal():
    n = 50_000
    s, h = granvdf.langevin.run(dim=2, particles=n, steps=2_000, burn_in=2_000, seed=3,
                                final_velocities=True, corr_lags=0)
    v = h["final_velocities"]
    assert v.shape == (n, 2)
    # the final velocities are independent draws of P_st: <u_x^2> within 4 SE
    m = exact.moments(2)
    var = np.mean(v[:, 0] ** 2)
    se = math.sqrt((m["component_moments"][1] - m["var_component"] ** 2) / n)
    assert abs(var - m["var_component"]) < 4 * se
    # the histogram against the exact density at the bin centres: the bins' counts are Poisson
    x, count, dens = h["component_x"], h["component_count"], h["component_density"]
    assert np.allclose(h["component_exact"], exact.component_pdf(x))
    width = x[1] - x[0]
    total = count.sum()
    big = count > 400
    # the mean density over a bin differs from the centre value by ~ p'' w^2/24: far below 1 %
    sigma = np.sqrt(count[big]) / (total * width)
    z = (dens[big] - h["component_exact"][big]) / np.hypot(sigma, 0.01 * h["component_exact"][big])
    assert np.max(np.abs(z)) < 5, z


def test_same_seed_same_result_whatever_the_thread_count():
    a, ha = granvdf.langevin.run(particles=5_000, steps=500, seed=11, threads=1)
    b, hb = granvdf.langevin.run(particles=5_000, steps=500, seed=11, threads=2)
    assert a["flatness"] == b["flatness"] and a["var_component"] == b["var_component"]
    assert np.array_equal(ha["component_count"], hb["component_count"])


def test_exact_functions_are_normalised_and_consistent():
    u = np.linspace(-60, 60, 240_001)
    for dim in (1, 2, 3):
        p = exact.component_pdf(u, dim=dim, gamma=2.0, noise=1.5)
        assert np.trapezoid(p, u) == pytest.approx(1, abs=1e-6)
        assert np.trapezoid(u * u * p, u) == pytest.approx(
            exact.var_component(dim, 2.0, 1.5), rel=1e-5)
        s = np.linspace(0, 80, 160_001)
        surface = 2 * math.pi ** (dim / 2) / math.gamma(dim / 2)
        assert np.trapezoid(surface * s ** (dim - 1) * exact.density(s, dim, 2.0, 1.5), s) \
            == pytest.approx(1, abs=1e-6)
        assert np.trapezoid(exact.speed_pdf(s, dim, 2.0, 1.5), s) == pytest.approx(1, abs=1e-6)
        assert exact.speed_cdf(3.0, dim, 2.0, 1.5) == pytest.approx(
            np.trapezoid(exact.speed_pdf(s[s <= 3.0], dim, 2.0, 1.5), s[s <= 3.0]), abs=1e-6)
        assert exact.speed_moment(2, dim, 2.0, 1.5) == pytest.approx(
            dim * exact.var_component(dim, 2.0, 1.5))


def test_exact_functions_keep_the_shape_like_ufuncs():
    assert isinstance(exact.component_pdf(0.3), float)
    grid = np.ones((3, 4))
    assert exact.component_pdf(grid).shape == (3, 4)
    assert exact.density([0.0, 1.0]).shape == (2,)


def test_bad_input_raises_the_cli_message():
    with pytest.raises(granvdf.GranvdfError, match=r"dt = -1 is out of range"):
        granvdf.langevin.run(dt=-1.0)
    with pytest.raises(granvdf.GranvdfError, match="scheme"):
        granvdf.langevin.run(scheme="rk4")
    with pytest.raises(granvdf.GranvdfError, match="noise_law"):
        granvdf.langevin.run(noise_law="cauchy")
    with pytest.raises(granvdf.GranvdfError, match="dim"):
        exact.moments(dim=4)
    with pytest.raises(ValueError):  # GranvdfError is a ValueError
        exact.speed_moment(7)


def test_kicks_in_1d_meet_the_exact_laplace_law():
    """noise_law="kicks": Coulomb friction driven by Poisson kicks of exponential size in 1D has
    an exact law (an atom at rest and a Laplace part); the ensemble meets its <u_x^2>, flatness
    and atom within 4 standard errors, and a sample of sizes is taken as the size law."""
    s, _ = granvdf.langevin.run(dim=1, gamma=1.0, dt=0.05, particles=8000, steps=2000,
                                burn_in=400, noise_law="kicks", kick_rate=0.8,
                                kick_size="exp:0.7", corr_lags=0)
    assert s["noise_law"] == "kicks"
    for m in ("var_component", "flatness"):
        assert abs(s[m] - s[m + "_exact"]) < 4 * s[m + "_err"], (m, s[m], s[m + "_exact"])
    p0 = s["kicks"]["zero_fraction_exact"]
    assert abs(s["zero_fraction"] - p0) < 4 * (p0 * (1 - p0) / 8000) ** 0.5
    s2, _ = granvdf.langevin.run(dim=2, particles=64, steps=10, noise_law="kicks",
                                 kick_rate=1.0, kick_sizes=[0.5, 1.0, 1.5], corr_lags=0)
    assert s2["kicks"]["size"] == "empirical:3"
    with pytest.raises(granvdf.GranvdfError, match="needs kick_rate"):
        granvdf.langevin.run(noise_law="kicks")


def test_kicks_with_gaussian_noise_on_top_meet_the_mean_speed_identity():
    """kick_noise adds Gaussian noise D on top of the kicks: <|u|> = (2 d D + lambda <J^2>) /
    (2 gamma) holds within 4 standard errors, and the summary names the mixed law."""
    s, _ = granvdf.langevin.run(dim=2, gamma=1.0, dt=0.02, particles=8000, steps=2000,
                                burn_in=400, noise_law="kicks", kick_rate=1.3,
                                kick_size="exp:0.5", kick_noise=0.3, corr_lags=0)
    assert s["noise_law"] == "kicks+gaussian" and s["noise"] == 0.3
    m1 = s["speed_moments"][0]
    assert m1["exact"] == s["kicks"]["mean_speed_exact"]
    assert abs(m1["measured"] - m1["exact"]) < 4 * m1["err"], m1
    with pytest.raises(granvdf.GranvdfError, match="need noise_law"):
        granvdf.langevin.run(kick_noise=0.3)
