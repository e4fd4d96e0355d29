"""The Kramers-Moyal estimator on a process whose coefficients are known exactly."""

import numpy as np
import pytest

import granvdf
from granvdf import infer


def ou_1d(k, d, dt, frames, particles, seed):
    """du = -k u dt + sqrt(2 D) dW in 1D, sampled exactly every dt from its stationary law."""
    rng = np.random.default_rng(seed)
    decay, kick = np.exp(-k * dt), np.sqrt(d / k * (1 - np.exp(-2 * k * dt)))
    v = np.empty((frames, particles))
    v[0] = np.sqrt(d / k) * rng.standard_normal(particles)
    for f in range(1, frames):
        v[f] = v[f - 1] * decay + kick * rng.standard_normal(particles)
    return v


def test_an_ornstein_uhlenbeck_series_gives_its_drift_and_noise_at_zero_lag():
    k, d, dt = 1.0, 0.5, 0.01
    r = infer.km(ou_1d(k, d, dt, 2000, 400, 3), lag=dt, bins=8, groups=20, s_max=1.5)
    assert r["dim"] == 1 and len(r["lags"]) == 4
    z = infer.table(r["zero_lag"])
    ok = z["count"] > 10_000
    assert ok.sum() >= 5
    # errors from 20 particle sets: Student's t with 19 degrees of freedom, P(|t| > 5) ~ 1e-4
    assert np.all(np.abs(z["d1_par"][ok] + k * z["s_mean"][ok]) < 5 * z["d1_par_err"][ok])
    assert np.all(np.abs(z["d2_par"][ok] - d) < 5 * z["d2_par_err"][ok])
    # 1D has no direction across the velocity
    assert np.all(np.isnan(z["d2_perp"]))
    # Gaussian increments at the shortest lag: kurtosis ratio 1
    first = infer.table(r["lags"][0]["bins"])
    assert np.all(np.abs(first["kurtosis_ratio"][ok] - 1) < 0.05)
    # in 1D also at v itself: the drift -k v, odd in v
    zv = infer.table(r["by_velocity"]["zero_lag"])
    okv = zv["count"] > 10_000
    assert okv.sum() >= 8 and np.any(zv["s_mean"][okv] < 0) and np.any(zv["s_mean"][okv] > 0)
    assert np.all(np.abs(zv["d1_par"][okv] + k * zv["s_mean"][okv]) < 5 * zv["d1_par_err"][okv])


def test_a_kernel_estimate_of_a_1d_ornstein_uhlenbeck_series_meets_its_drift_and_noise():
    k, d, dt = 1.0, 0.5, 0.01
    r = infer.km(ou_1d(k, d, dt, 2000, 400, 5), lag=dt, bins=8, groups=20, s_max=1.5,
                 kernel=0.2)
    assert "kernel" in r and r["kernel"]["bandwidth"] == 0.2
    z = infer.table(r["kernel"]["zero_lag"])
    ok = z["count"] > 10_000
    assert ok.sum() >= 5
    # the drift is linear in s: exact at each centre's weighted mean speed; t with 19 dof
    assert np.all(np.abs(z["d1_par"][ok] + k * z["s_mean"][ok]) < 5 * z["d1_par_err"][ok])
    assert np.all(np.abs(z["d2_par"][ok] - d) < 5 * z["d2_par_err"][ok])
    # without kernel=, no kernel estimate
    assert "kernel" not in infer.km(ou_1d(k, d, dt, 50, 8, 5), lag=dt, bins=2, groups=2)


def test_increments_from_flagged_frames_give_the_drift_of_their_own_step():
    """An OU velocity whose relaxation rate after even frames is 1 and after odd ones 4: the
    increments from even frames alone meet -(1 - exp(-k dt)) s / dt of k = 1, from odd ones of
    k = 4 (one lag, exact at every lag-1 step)."""
    dt, d, frames, particles = 0.01, 0.5, 2000, 400
    rng = np.random.default_rng(11)
    v = np.empty((frames, particles))
    v[0] = np.sqrt(d) * rng.standard_normal(particles)
    rates = (1.0, 4.0)
    for f in range(1, frames):
        k = rates[(f - 1) % 2]
        decay, kick = np.exp(-k * dt), np.sqrt(d / k * (1 - np.exp(-2 * k * dt)))
        v[f] = v[f - 1] * decay + kick * rng.standard_normal(particles)
    for parity, k in enumerate(rates):
        starts = np.arange(frames) % 2 == parity
        r = infer.km(v, lag=dt, lags=(1,), bins=6, groups=20, s_max=1.2, starts=starts)
        assert r["start_frames"] == frames // 2
        b = infer.table(r["lags"][0]["bins"])
        ok = b["count"] > 10_000
        assert ok.sum() >= 4
        exact = -(1 - np.exp(-k * dt)) * b["s_mean"][ok] / dt
        # errors from 20 particle sets: Student's t with 19 degrees of freedom
        assert np.all(np.abs(b["d1_par"][ok] - exact) < 5 * b["d1_par_err"][ok]), (k, b["d1_par"])
    with pytest.raises(granvdf.GranvdfError, match="flags for 2000 frames"):
        infer.km(v, lag=dt, lags=(1,), starts=np.ones(10, dtype=bool))


def test_bad_arrays_and_lags_are_refused_by_name():
    v = np.ones((10, 4, 2))
    with pytest.raises(granvdf.GranvdfError, match="frames, particles, dim"):
        infer.km(np.ones(5), lag=0.1)
    with pytest.raises(granvdf.GranvdfError, match="lag 10 is out of range"):
        infer.km(v, lag=0.1, lags=(1, 10), groups=2)
    v[3, 1, 0] = np.nan
    with pytest.raises(granvdf.GranvdfError, match="not finite"):
        infer.km(v, lag=0.1, groups=2)


def test_the_verdict_on_an_ornstein_uhlenbeck_series_finds_a_markov_process_with_a_linear_drift(
        tmp_path):
    k, d, dt = 1.0, 0.5, 0.05
    v = ou_1d(k, d, dt, 1500, 200, 5)
    r = infer.model(v, lag=dt, out=tmp_path / "ou")
    for f in ["km.json", "verdict.json", "law.csv", "km_law.png"]:
        assert (tmp_path / "ou" / f).exists(), f
    verdict = r["verdict"]
    # a drift -k s is no constant: the Coulomb law is rejected; the noise is constant
    assert verdict["drift_constant"]["p_value"] < 1e-6
    assert r["correction"] is None
    # the bed's T is the stationary D/k within its error
    assert abs(verdict["bed"]["t"] - d / k) < 4 * verdict["bed"]["t_err"]
    with pytest.raises(granvdf.GranvdfError, match="force=True"):
        infer.model(v, lag=dt, out=tmp_path / "ou")
    infer.model(v, lag=dt, out=tmp_path / "ou", force=True)
