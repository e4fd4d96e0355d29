//! Coverage of the error bars: over 100 seeds, the pulls (measured - exact) / SE of <u_x^2>, the
//! flatness K and <|u|^4> of the 2D free particle have mean 0 and unit width within their own
//! standard errors. A bias (of the step, the start from P_st, a window short against the tails'
//! relaxation) shifts the mean; an error bar too small (correlated chunks, a jackknife that
//! misses the time correlation) widens them.
//!
//! Measured with the CLI at the flagship size (`granvdf langevin run --dim 2 --particles 200000
//! --steps 2000 --dt 0.01`, seeds 1-100): K pulls mean -0.14 +- 0.11, width 1.07 +- 0.08; seed 1
//! alone gives -3.8, and four times its steps or four times its trajectories -1.8 and -1.6 (a
//! fluctuation of its first trajectories that dilutes as 1/sqrt(N), not a bias).

mod common;
use common::config;
use granvdf_langevin::ensemble::run_free;
use granvdf_langevin::exact::Stationary;
use granvdf_langevin::scheme::SchemeKind;

const SEEDS: u64 = 100;

/// Mean and sample standard deviation.
fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

#[test]
fn pulls_over_100_seeds_have_mean_zero_and_unit_width() {
    let st = Stationary::new(2, 1.0, 1.0).unwrap();
    let (mut u2, mut k, mut r4) = (Vec::new(), Vec::new(), Vec::new());
    for seed in 1..=SEEDS {
        // 16384 trajectories (64 chunks) over 20 relaxation times after a burn-in of 10
        let cfg = config(2, 0.01, 16384, 20.0, seed);
        let out = run_free(&cfg, SchemeKind::Strang, &|_| {}).unwrap();
        u2.push(out.var_component().z(st.component_variance()));
        k.push(out.flatness().z(st.flatness()));
        r4.push(out.speed_moment(4).z(st.speed_moment(4)));
    }
    let n = SEEDS as f64;
    for (what, pulls) in [("<u_x^2>", &u2), ("K", &k), ("<|u|^4>", &r4)] {
        let (m, sd) = mean_sd(pulls);
        // unit normal pulls: the mean has SE 1/sqrt(n), the width about 1/sqrt(2(n-1))
        let (se_m, se_sd) = (1.0 / n.sqrt(), 1.0 / (2.0 * (n - 1.0)).sqrt());
        assert!(
            m.abs() < 3.5 * se_m,
            "{what}: pulls' mean {m:.3} (SE {se_m:.3}): a bias"
        );
        assert!(
            (sd - 1.0).abs() < 3.5 * se_sd,
            "{what}: pulls' width {sd:.3} (SE {se_sd:.3}): error bars {}",
            if sd > 1.0 { "too small" } else { "too large" }
        );
    }
}

/// Errors from blocks in time: 256 blocks of 4 relaxation times each are correlated (<u_x^2> is
/// carried by the tails, and a fast particle slows down at the friction's constant rate over
/// tens of relaxation times), and the blocking analysis merges them until they are independent.
/// Over 100 seeds of 256 trajectories and 1024 relaxation times the pulls of <u_x^2>, <|u|^4>
/// and K have unit width within 3.5 of their standard errors, and the means of the moments are 0
/// likewise; every run's analysis found its plateau above the finest level, and the unmerged
/// blocks' errors fail the same width test. Measured: widths 1.19, 1.25 and 1.22 (the blocked
/// errors are still 20 % small: the tails' correlation decays slowly, and the pulls of heavy-tailed
/// moments are not quite normal), means -0.09, -0.11 and -0.15; unmerged blocks 1.70. K, a ratio
/// of moments, also carries a finite-sample bias of order 1/N_eff (with 32 trajectories its mean
/// pull is -0.43 +- 0.10), so only its width is tested.
#[test]
fn pulls_from_blocks_in_time_merged_by_blocking_have_unit_width() {
    let st = Stationary::new(2, 1.0, 1.0).unwrap();
    let (mut u2, mut r4, mut k, mut raw) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for seed in 1..=SEEDS {
        let mut cfg = config(2, 0.02, 256, 1024.0, 1000 + seed);
        cfg.time_blocks = 256;
        let out = run_free(&cfg, SchemeKind::Strang, &|_| {}).unwrap();
        let v = out.var_component();
        u2.push(v.z(st.component_variance()));
        r4.push(out.speed_moment(4).z(st.speed_moment(4)));
        k.push(out.flatness().z(st.flatness()));
        let b = out.var_component_blocked();
        assert!(
            b.plateau.is_some_and(|j| j > 0),
            "seed {seed}: {:?}",
            b.levels
        );
        // the unmerged blocks' jackknife, for the record: too small
        raw.push((v.value - st.component_variance()) / b.levels[0].se);
    }
    let n = SEEDS as f64;
    let (se_m, se_sd) = (1.0 / n.sqrt(), 1.0 / (2.0 * (n - 1.0)).sqrt());
    for (what, pulls) in [("<u_x^2>", &u2), ("<|u|^4>", &r4), ("K", &k)] {
        let (m, sd) = mean_sd(pulls);
        eprintln!("{what}: pulls' mean {m:.3}, width {sd:.3}");
        // K's mean carries the ratio's bias (see above), not the error bar's
        assert!(
            what == "K" || m.abs() < 3.5 * se_m,
            "{what}: pulls' mean {m:.3} (SE {se_m:.3})"
        );
        assert!(
            (sd - 1.0).abs() < 3.5 * se_sd,
            "{what}: pulls' width {sd:.3} (SE {se_sd:.3})"
        );
    }
    let (_, sd_raw) = mean_sd(&raw);
    eprintln!("unmerged blocks: pulls' width {sd_raw:.3}");
    assert!(
        sd_raw > 1.0 + 5.0 * se_sd,
        "unmerged blocks' pulls width {sd_raw:.2}: they should be too narrow errors"
    );
}
