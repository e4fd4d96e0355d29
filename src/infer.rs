//! `granvdf infer INPUT`: the Kramers-Moyal coefficients of a bed's horizontal velocity by speed
//! (see [`granvdf::infer`]); prints the zero-lag drift and noise beside the Coulomb law.

use crate::interop::{settings_of, Window};
use clap::Args;
use granvdf::infer::correct::Correction;
use granvdf::infer::km::{KmEstimate, KmSettings};
use granvdf::infer::{Extent, Inference};
use granvdf::output::{refuse_existing, replace_existing};
use granvdf::Result;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct InferArgs {
    /// A run folder that kept a fine dump (output.dump_interval, e.g. 0.05), a LAMMPS dump
    /// with --scene, or a NumPy .npy array of velocities, shape (frames, particles, dim) or
    /// (frames, particles) for one component, with --lag.
    input: PathBuf,
    /// Sampling interval of a .npy array's frames, in the time unit of its velocities.
    #[arg(long)]
    lag: Option<f64>,
    /// The scene of a LAMMPS dump (preset or file).
    #[arg(long)]
    scene: Option<String>,
    /// Time step (sqrt(d/g)) of a LAMMPS dump without a scene.
    #[arg(long, default_value_t = 1e-4)]
    dt: f64,
    /// Window START:END in drive cycles, instead of the scene's.
    #[arg(long, value_parser = crate::interop::parse_window)]
    window: Option<Window>,
    /// Lags in dump intervals, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8")]
    lags: Vec<usize>,
    /// Speed bins from 0 to --s-max.
    #[arg(long, default_value_t = 16)]
    bins: usize,
    /// Upper end of the speed bins, sqrt(g d) (default: the 99th percentile of the speeds).
    #[arg(long)]
    s_max: Option<f64>,
    /// Disjoint sets of spheres the errors come from.
    #[arg(long, default_value_t = 8)]
    groups: usize,
    /// Also a kernel estimate at the bins' centres: an Epanechnikov kernel of this bandwidth in
    /// speed, sqrt(g d) (km_kernel.csv, km.json's `kernel`, and its curves in the figures).
    #[arg(long)]
    kernel: Option<f64>,
    /// Only increments that start in drive-phase bin I of N (I/N, from 0: bin 0 holds phases
    /// [0, 1/N) of the cycle), to see whether drift and noise follow the drive; a dump of a
    /// driven scene, without --model.
    #[arg(long, value_parser = parse_phase_bin)]
    phase_bin: Option<[usize; 2]>,
    /// Output folder (default out/infer-NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also the verdict: the model a(s), D(s) read off the bed and the Coulomb model fitted to
    /// it, their speed laws against the bed's, T and K.
    #[arg(long)]
    model: bool,
    /// With --model: correct the coefficients for the finite lag by simulating the model at the
    /// dump's interval until its estimates at the shortest lag meet the bed's (--correct-steps).
    #[arg(long, requires = "model")]
    correct: bool,
    /// With --correct: the correction's steps (1 to 100; each simulates the model once). The
    /// residuals of each step are printed: where the shortest lag's still falls, more steps
    /// lower it.
    #[arg(long, default_value_t = granvdf::infer::CORRECTION_STEPS, requires = "correct", value_parser = correction_steps)]
    correct_steps: usize,
    /// Replace an earlier estimate there.
    #[arg(long)]
    force: bool,
}

pub fn run(a: InferArgs) -> Result {
    let out = crate::interop::out_or_default(&a.out, "infer", Some(&a.input));
    refuse_existing(&out, "km.json", a.force)?;
    let k = KmSettings {
        lags: a.lags.clone(),
        bins: a.bins,
        groups: a.groups,
        s_max: a.s_max,
        kernel: a.kernel,
        phase_bin: a.phase_bin,
        ..Default::default()
    };
    let extent = Extent::with_steps(a.model, a.correct, a.correct_steps);
    let got = estimate(&a, &k, &extent, &out)?;
    print_coefficients(&got.km);
    let mut wrote = "km.csv, km.json, km_drift.png, km_noise.png".to_string();
    if got.km.kernel.is_some() {
        wrote += ", km_kernel.csv";
    }
    if got.km.by_velocity.is_some() {
        wrote += ", km_velocity.csv, km_velocity.png";
    }
    if let Some(c) = &got.correction {
        print_correction(c);
        wrote += ", correction.json";
    }
    if let Some(v) = &got.verdict {
        print_verdict(v);
        wrote += ", verdict.json, law.csv, jumps.csv, km_law.png, km_vacf.png";
    }
    eprintln!("granvdf: wrote {}/{{{wrote}}}", out.display());
    Ok(())
}

/// `I/N`: drive-phase bin I of N.
/// `--correct-steps`: 1 to 100.
fn correction_steps(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=100).contains(&n) => Ok(n),
        _ => Err(format!("{s} is out of range: 1 to 100 correction steps")),
    }
}

fn parse_phase_bin(s: &str) -> std::result::Result<[usize; 2], String> {
    let bad = || format!("`{s}` is not a phase bin: give I/N, bin I (from 0) of N, e.g. 3/8");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let i: usize = i.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || i >= n {
        return Err(format!("`{s}`: bin I of N needs N >= 1 and 0 <= I < N"));
    }
    Ok([i, n])
}

/// Estimates the coefficients (and what `extent` adds) of a .npy array of velocities or of a
/// dump, claiming `out` for them once the input is checked.
fn estimate(a: &InferArgs, k: &KmSettings, extent: &Extent, out: &Path) -> Result<Inference> {
    let npy = a.input.extension().is_some_and(|e| e == "npy");
    Ok(if npy {
        let (v, shape) = npy_velocities(a)?;
        let _held = replace_existing(out, &["km.json"], a.force)?;
        granvdf::infer::infer_velocities(
            &v,
            shape[0],
            shape[1],
            shape[2],
            a.lag.unwrap_or(0.0),
            k,
            extent,
            out,
        )?
    } else {
        if a.lag.is_some() {
            return Err(format!("--lag is for a .npy array; {} takes its sampling interval from its dump (and --scene or --dt)", a.input.display()).into());
        }
        let s = settings_of(Some(&a.input), a.scene.as_deref(), a.dt, a.window)?;
        let _held = replace_existing(out, &["km.json"], a.force)?;
        granvdf::infer::infer(&s, k, extent, out)?
    })
}

/// Prints the drift along the velocity and the noise (across it; along it in 1D) by speed bin,
/// at zero lag where extrapolated, else at the one lag.
fn print_coefficients(est: &KmEstimate) {
    let (label, bins) = match &est.zero_lag {
        Some(z) => ("extrapolated to zero lag", z),
        None => ("at the one lag", &est.lags[0].bins),
    };
    let phase = match (est.phase_bin, est.start_frames) {
        (Some([i, n]), Some(f)) => format!(", increments from the {f} in phase bin {i}/{n}"),
        _ => String::new(),
    };
    println!(
        "{} spheres, {} frames every {:.4}{phase}; {label}:",
        est.particles, est.frames, est.dt
    );
    // in 1D the noise is along the velocity: there is no direction across it
    let one = est.dim == 1;
    println!(
        "     s    count   D1_par (Coulomb: -gamma)   {} (Coulomb: D)",
        if one { "D2" } else { "D2_perp" }
    );
    for b in bins.iter().filter(|b| b.count > 0) {
        let (n, ne) = b.shown_noise(est.dim);
        println!(
            "{:6.3} {:8} {:>10.4} ± {:<8.4}     {:>10.5} ± {:<8.5}",
            b.s_mean, b.count, b.d1_par, b.d1_par_err, n, ne
        );
    }
}

/// Prints the finite-lag correction: the residuals of each step, then the raw and corrected
/// drift and noise by speed.
fn print_correction(c: &Correction) {
    println!("finite-lag correction (largest |bed - model| / error at each lag, per step):");
    for (i, it) in c.iterations.iter().enumerate() {
        let f = |x: &[f64]| {
            x.iter()
                .map(|r| format!("{r:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "  {}: drift {}   noise {}",
            if i == 0 {
                "raw      ".to_string()
            } else {
                format!("step {i:<4}")
            },
            f(&it.drift_residual),
            f(&it.noise_residual)
        );
    }
    println!("     s   drift raw -> corrected   noise raw -> corrected");
    for i in 0..c.speeds.len() {
        println!(
            "{:6.3} {:>9.4} -> {:<9.4}   {:>8.4} -> {:<8.4}",
            c.speeds[i], c.raw_drift[i], c.drift[i], c.raw_noise[i], c.noise[i]
        );
    }
}

/// The velocities of a .npy input with their shape (frames, particles, dim), checked against
/// the options a dump takes.
fn npy_velocities(a: &InferArgs) -> Result<(Vec<f64>, [usize; 3])> {
    let name = a.input.display();
    if a.lag.is_none() {
        return Err(format!("{name}: a .npy array has no clock: give its sampling interval with --lag (e.g. --lag 0.05)").into());
    }
    if a.scene.is_some() || a.window.is_some() {
        return Err(format!("{name}: --scene and --window are for dumps; cut the array's frames in NumPy (v[start:end])").into());
    }
    let arr = granvdf::interop::npy::read(&a.input)?;
    let shape = match arr.shape[..] {
        [f, p] => [f, p, 1],
        [f, p, d] => [f, p, d],
        _ => {
            return Err(format!(
                "{name}: shape {:?}: the velocities must be (frames, particles, dim) or (frames, particles)",
                arr.shape
            )
            .into())
        }
    };
    Ok((arr.data, shape))
}

/// The verdict: the Coulomb constants with their chi^2, and T, K and the speed law per model.
fn print_verdict(v: &granvdf::infer::model::Verdict) {
    let yes = |b: bool| if b { "yes" } else { "no" };
    let (dc, nc) = (&v.drift_constant, &v.noise_constant);
    let (coulomb_like, constant_noise) = v.coulomb_like();
    println!(
        "drift and noise fitted by a constant (chi2 tests constancy; p > {} passes):",
        granvdf::infer::model::CONSTANT_P
    );
    println!(
        "  drift -gamma: {:.4} ± {:.4}, chi2 {:.1} for {} dof, p = {:.2e}: Coulomb-like? {}",
        dc.value,
        dc.err,
        dc.chi2,
        dc.dof,
        dc.p_value,
        yes(coulomb_like)
    );
    println!(
        "  noise D:      {:.4} ± {:.4}, chi2 {:.1} for {} dof, p = {:.2e}: constant? {}",
        nc.value,
        nc.err,
        nc.chi2,
        nc.dof,
        nc.p_value,
        yes(constant_noise)
    );
    println!(
        "Coulomb model at the means over the bed's increments: gamma = {:.4}, D = {:.4}",
        -dc.bed_mean, nc.bed_mean
    );
    let (b, i, c) = (&v.bed, &v.inferred, &v.coulomb);
    println!("            bed               inferred   Coulomb");
    println!(
        "T  {:>9.5} ± {:<8.5} {:>9.5} {:>9.5}",
        b.t, b.t_err, i.t, c.t
    );
    println!(
        "K  {:>9.4} ± {:<8.4} {:>9.4} {:>9.4}",
        b.k, b.k_err, i.k, c.k
    );
    println!(
        "speed law of the inferred model against the bed's histogram: chi2 {:.1} for {} bins",
        v.law_chi2, v.law_dof
    );
    let r = &v.rest;
    println!(
        "at rest (|v_h| <= {}): bed {:.4}, inferred {:.4}, Coulomb {:.4}; the bed's launches: {:.3} per unit rest time, speed after one frame {:.3} (quartiles {:.3}-{:.3}), rest episodes {:.3} long ({} inside the window)",
        r.threshold,
        r.fraction,
        v.rest_fraction_inferred,
        v.rest_fraction_coulomb,
        r.launch_rate,
        r.launch_speed[1],
        r.launch_speed[0],
        r.launch_speed[2],
        r.episode_mean,
        r.episodes
    );
    let ck = &v.markov;
    let ratio = ck.chi2 / ck.dof as f64;
    println!(
        "Chapman-Kolmogorov, {} and {} dump intervals: chi2/dof {:.2} ({:.1} for {}, p = {:.2e}): Markov? {} (the verdict is chi2/dof < {}: an exact Ornstein-Uhlenbeck velocity gives up to 2.8 at short lags, where its p-value is small too, since binned speeds are not exactly Markov)",
        ck.lag_steps,
        2 * ck.lag_steps,
        ratio,
        ck.chi2,
        ck.dof,
        ck.p_value,
        yes(v.markov()),
        granvdf::infer::markov::MARKOV_RATIO
    );
    print_jumps(v);
    if let Some(r) = &v.resting {
        println!(
            "with a resting state (drift and noise of the moving spheres, their stops by speed, {:.3} launches per unit rest time): T {:.5} ± {:.5}, K {:.4}, K_moving {:.4}, at rest {:.4} ± {:.4} (bed {:.4})",
            r.launch_rate, r.t, r.t_err, r.k, r.k_moving, r.at_rest, r.at_rest_err, v.rest.fraction
        );
    }
    if let Some(k) = &v.kicked {
        let pairs: Vec<String> = k
            .kurtosis_speeds
            .iter()
            .zip(k.kurtosis_bed.iter().zip(&k.kurtosis_model))
            .map(|(s, (b, m))| format!("{s:.2}: {b:.1}/{m:.1}"))
            .collect();
        println!(
            "with the kicks by speed (|dv| > {} between frames as a jump kernel, the rest as drift and noise; {} bins' noise held at the floor): T {:.5} ± {:.5}, K {:.4}, K_moving {:.4}, at rest {:.4} ± {:.4}; the increments' kurtosis ratio bed/model by speed {}",
            k.threshold,
            k.noise_floored,
            k.t,
            k.t_err,
            k.k,
            k.k_moving,
            k.at_rest,
            k.at_rest_err,
            pairs.join(", ")
        );
    }
    let t = &v.vacf;
    println!(
        "K of the moving part (|v_h| > {}): inferred {:.4}, Coulomb {:.4}",
        granvdf::analysis::MOVING_SPEED,
        v.k_moving_inferred,
        v.k_moving_coulomb
    );
    println!(
        "velocity autocorrelation to t = {:.2}: the bed's dips to {:.3} ± {:.3} of C(0), the model's C differs by up to {:.3}; Green-Kubo D bed {:.4} ± {:.4}, model {:.4} ({:.2}x): the model holds the bed's memory? {} (D_GK within {:.0} % and no dip)",
        (t.bed.c.len() - 1) as f64 * t.bed.dt,
        t.bed_dip,
        t.bed_dip_err,
        t.max_diff,
        t.bed.green_kubo,
        t.bed.green_kubo_err,
        t.model.green_kubo,
        t.green_kubo_ratio,
        yes(t.holds),
        100.0 * granvdf::infer::vacf::VACF_TOLERANCE
    );
}

/// The kicks by speed at the threshold 0.1: rate, median size and direction per speed bin.
fn print_jumps(v: &granvdf::infer::model::Verdict) {
    println!("kicks by speed (|dv| > 0.1 between frames; along: <J . e>/<|J|>, -1 braking, 0 isotropic):");
    println!("     s        rate              median |J|   along");
    for b in &v.jumps {
        let Some(j) = b.by_threshold.iter().find(|j| j.threshold == 0.1) else {
            continue;
        };
        if j.count == 0 {
            continue;
        }
        println!(
            "{:6.3} {:>9.3} ± {:<8.3} {:>8.3}   {:>+7.3}",
            0.5 * (b.s_lo + b.s_hi),
            j.rate,
            j.rate_err,
            j.size_median,
            j.along
        );
    }
}

#[derive(Args)]
pub struct BenchInferArgs {
    /// Spheres of the synthetic (Ornstein-Uhlenbeck) bed.
    #[arg(long, default_value_t = 1000, value_parser = crate::count)]
    particles: usize,
    /// Frames of it.
    #[arg(long, default_value_t = 4000)]
    frames: usize,
    /// Lags in sampling intervals.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8")]
    lags: Vec<usize>,
    /// Speed bins.
    #[arg(long, default_value_t = 16)]
    bins: usize,
    /// Worker threads (default: every core).
    #[arg(long)]
    threads: Option<usize>,
    /// Timed estimates (the median is reported).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
}

pub fn bench(a: BenchInferArgs) -> Result {
    let b = granvdf::infer::bench::InferBench {
        particles: a.particles,
        frames: a.frames,
        dim: 2,
        lags: a.lags,
        bins: a.bins,
        threads: a.threads,
        repeat: a.repeat,
    };
    println!(
        "{}",
        serde_json::to_string(&granvdf::infer::bench::bench(&b)?)?
    );
    Ok(())
}
