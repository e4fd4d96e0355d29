//! `granvdf._granvdf`: the native half of the Python package. Each function calls the granvdf
//! library, returns its typed summary as JSON text (the Python half turns it into a dict with
//! the same keys as the CLI's summary.json) and its arrays as numpy arrays. Errors are raised as
//! `granvdf.GranvdfError` with the library's message (the key, the value, the range).

use granvdf::fit::{self, ErrorScale, FitOptions};
use granvdf::jobs::ensemble::{self, EnsembleSettings};
use granvdf::jobs::fokker_planck::{self, Problem, RelaxSettings};
use granvdf_langevin::exact::{self, Stationary};
use granvdf_langevin::kicks::{KickSize, Kicks};
use granvdf_langevin::normal::NoiseLaw;
use granvdf_langevin::scheme::SchemeKind;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

create_exception!(
    granvdf,
    GranvdfError,
    pyo3::exceptions::PyValueError,
    "A granvdf input or run error; the message names the field and its allowed range."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    GranvdfError::new_err(e.to_string())
}

fn json(v: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(v).map_err(err)
}

/// Parses a choice the way the CLI does (its value names).
fn choice<T: std::str::FromStr<Err = String>>(field: &str, s: &str) -> PyResult<T> {
    s.parse().map_err(|e: String| err(format!("{field} = {e}")))
}

fn arr<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// A Langevin ensemble (free particles): the summary and, in a dict, the component and speed
/// histograms, the VACF and MSD and, with `keep_final`, the final velocities (particles x dim).
#[pyfunction]
#[pyo3(signature = (dim, gamma, noise, dt, particles, steps, burn_in, scheme, seed, noise_law, threads, sample_every, hist_every, hist_bins, hist_range, corr_time, corr_lags, keep_final, kick_rate, kick_size, kick_sizes, kick_noise))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn langevin_run<'py>(
    py: Python<'py>,
    dim: usize,
    gamma: f64,
    noise: f64,
    dt: f64,
    particles: usize,
    steps: usize,
    burn_in: usize,
    scheme: &str,
    seed: u64,
    noise_law: &str,
    threads: Option<usize>,
    sample_every: usize,
    hist_every: usize,
    hist_bins: usize,
    hist_range: f64,
    corr_time: f64,
    corr_lags: usize,
    keep_final: bool,
    kick_rate: Option<f64>,
    kick_size: Option<String>,
    kick_sizes: Option<Vec<f64>>,
    kick_noise: Option<f64>,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let scheme: SchemeKind = scheme.parse().map_err(err)?;
    let (kicks, noise_law, noise) = kick_law(
        noise_law, noise, kick_rate, kick_size, kick_sizes, kick_noise,
    )?;
    let settings = EnsembleSettings {
        dim,
        gamma,
        noise,
        dt,
        scheme,
        noise_law,
        seed,
        sample_every,
        hist_every,
        particles,
        steps,
        burn_in,
        corr_time,
        corr_lags,
        hist_bins,
        hist_range,
        threads: threads.unwrap_or(0),
        keep_final,
        kicks,
        ..EnsembleSettings::default()
    };
    let mut job = settings.job(None, PathBuf::new());
    let (summary, out) = py
        .detach(|| ensemble::simulate(&mut job, &|_| {}))
        .map_err(err)?;
    let d = ensemble_arrays(py, &job, out, keep_final.then_some([particles, dim]))?;
    Ok((json(&summary)?, d))
}

/// The noise of a Langevin run: with `noise_law = "kicks"` Coulomb friction driven by Poisson
/// kicks of the given rate and size law, `kick_noise` (default 0) the Gaussian noise on top of
/// them; otherwise the named noise law at strength `noise`, no kick argument allowed. Returns
/// the kicks, the law of the Gaussian part and its strength.
fn kick_law(
    noise_law: &str,
    noise: f64,
    kick_rate: Option<f64>,
    kick_size: Option<String>,
    kick_sizes: Option<Vec<f64>>,
    kick_noise: Option<f64>,
) -> PyResult<(Option<Kicks>, NoiseLaw, f64)> {
    // "kicks": Coulomb friction driven by Poisson kicks in place of the Gaussian noise
    let kicks = if noise_law == "kicks" {
        let rate = kick_rate.ok_or_else(|| err("noise_law=\"kicks\" needs kick_rate (> 0)"))?;
        let size = match (kick_size, kick_sizes) {
            (Some(s), None) => s.parse::<KickSize>().map_err(err)?,
            (None, Some(v)) => KickSize::Empirical(v),
            _ => {
                return Err(err(
                    "noise_law=\"kicks\" needs one of kick_size (\"exp:MEAN\" or \"fixed:SIZE\") or kick_sizes (a sample)",
                ))
            }
        };
        let k = Kicks { rate, size };
        k.validate().map_err(err)?;
        Some(k)
    } else {
        if kick_rate.is_some()
            || kick_size.is_some()
            || kick_sizes.is_some()
            || kick_noise.is_some()
        {
            return Err(err(
                "kick_rate, kick_size, kick_sizes and kick_noise need noise_law=\"kicks\"",
            ));
        }
        None
    };
    let noise_law: NoiseLaw = if kicks.is_some() {
        NoiseLaw::Gaussian
    } else {
        noise_law
            .parse()
            .map_err(|e| err(format!("noise_law: {e}, or kicks")))?
    };
    // with kicks, `noise` is not used: the Gaussian noise on top of them is `kick_noise`
    let noise = if kicks.is_some() {
        kick_noise.unwrap_or(0.0)
    } else {
        noise
    };
    Ok((kicks, noise_law, noise))
}

/// The arrays of a finished ensemble, in a dict: the component and speed histograms (with the
/// exact law where known), the VACF and MSD by lag, and with `final_shape` = [particles, dim]
/// the final velocities in that shape.
fn ensemble_arrays<'py>(
    py: Python<'py>,
    job: &ensemble::EnsembleJob,
    out: granvdf_langevin::ensemble::Outcome,
    final_shape: Option<[usize; 2]>,
) -> PyResult<Bound<'py, PyDict>> {
    let (comp, speed) = ensemble::histograms(job, &out);
    let d = PyDict::new(py);
    for (prefix, h) in [("component", comp), ("speed", speed)] {
        d.set_item(format!("{prefix}_x"), arr(py, h.x))?;
        d.set_item(format!("{prefix}_count"), PyArray1::from_vec(py, h.count))?;
        d.set_item(format!("{prefix}_density"), arr(py, h.density))?;
        if let Some(e) = h.exact {
            d.set_item(format!("{prefix}_exact"), arr(py, e))?;
        }
    }
    let (lag, vacf): (Vec<f64>, Vec<f64>) = out.vacf().into_iter().unzip();
    let msd: Vec<f64> = out.msd().into_iter().map(|p| p.1).collect();
    d.set_item("lag", arr(py, lag))?;
    d.set_item("vacf", arr(py, vacf))?;
    d.set_item("msd", arr(py, msd))?;
    if let Some(shape) = final_shape {
        let v = arr(py, out.final_velocities).reshape(shape)?;
        d.set_item("final_velocities", v)?;
    }
    Ok(d)
}

/// One closed form of the stationary Coulomb-Langevin law at each point of `x`:
/// density (P_st at speed |u|), speed_pdf, speed_cdf, component_pdf, component_cdf.
#[pyfunction]
fn exact_eval<'py>(
    py: Python<'py>,
    what: &str,
    dim: usize,
    gamma: f64,
    noise: f64,
    x: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let st = Stationary::new(dim, gamma, noise).map_err(err)?;
    let f: fn(&Stationary, f64) -> f64 = match what {
        "density" => |s, x| s.density(x.abs()),
        "speed_pdf" => |s, x| s.speed_pdf(x),
        "speed_cdf" => |s, x| s.speed_cdf(x),
        "component_pdf" => |s, x| s.component_pdf(x),
        "component_cdf" => |s, x| s.component_cdf(x),
        other => return Err(err(format!("unknown exact function '{other}'"))),
    };
    let xs = x.as_slice().map_err(err)?;
    Ok(arr(py, xs.iter().map(|&u| f(&st, u)).collect()))
}

/// The scalar closed forms: <u_x^2>, flatness, <|u|^n> (n = 1..=4), <u_x^n> (even n to 8),
/// D_x, T/m, the relaxation time and the normalisation, as JSON.
#[pyfunction]
fn exact_scalars(dim: usize, gamma: f64, noise: f64) -> PyResult<String> {
    let st = Stationary::new(dim, gamma, noise).map_err(err)?;
    let component_moments: Vec<f64> = [2, 4, 6, 8].map(|n| st.component_moment(n)).to_vec();
    let speed_moments: Vec<f64> = (1..=4).map(|n| st.speed_moment(n)).collect();
    let v = serde_json::json!({
        "dim": dim, "gamma": gamma, "noise": noise, "a": st.a(),
        "var_component": st.component_variance(),
        "flatness": st.flatness(),
        "flatness_sample_variance": st.flatness_sample_variance(),
        "speed_moments": speed_moments,
        "component_moments": component_moments,
        "diffusion_x": exact::diffusion_x(dim, gamma, noise),
        "temperature_over_mass": exact::temperature(1.0, dim, noise, gamma),
        "relaxation_time": st.relaxation_time(gamma),
        "normalisation": st.normalisation(),
    });
    json(&v)
}

/// A Fokker-Planck problem as the Python side packs it: (dim, gamma, noise, cells, extent, grid,
/// friction, eps, rule, external).
#[derive(FromPyObject)]
struct ProblemArgs(
    usize,
    f64,
    f64,
    usize,
    Option<f64>,
    String,
    String,
    f64,
    String,
    [f64; 2],
);

impl ProblemArgs {
    fn problem(&self) -> PyResult<Problem> {
        let ProblemArgs(dim, gamma, noise, cells, extent, grid, friction, eps, rule, external) =
            self;
        Ok(Problem {
            dim: *dim,
            gamma: *gamma,
            noise: *noise,
            cells: *cells,
            extent: *extent,
            grid: choice("grid", grid)?,
            friction: choice("friction", friction)?,
            eps: *eps,
            rule: choice("rule", rule)?,
            external: *external,
        })
    }
}

/// The Fokker-Planck steady state: the summary, the axis nodes and the density (a vector on
/// the lines, nodes x nodes on the square, row = u_x) with P_st where it is known.
#[pyfunction]
fn fp_steady<'py>(
    py: Python<'py>,
    problem: ProblemArgs,
    flat_start: bool,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let (g, model) = problem.problem()?.build().map_err(err)?;
    let (summary, density) = py
        .detach(|| fokker_planck::steady(g, &model, flat_start))
        .map_err(err)?;
    let d = PyDict::new(py);
    let axis = g.axis();
    let n = axis.len();
    let exact = fokker_planck::reference(g, &model).map(|(f, _)| {
        (0..g.len())
            .map(|k| f(g.point(&axis, k)))
            .collect::<Vec<f64>>()
    });
    let square = matches!(g, granvdf_langevin::fp::Grid::Cartesian { .. });
    let shape = |v: Vec<f64>| -> PyResult<Bound<'py, PyAny>> {
        let a = arr(py, v);
        Ok(if square {
            a.reshape([n, n])?.into_any()
        } else {
            a.into_any()
        })
    };
    d.set_item("u", arr(py, axis.clone()))?;
    d.set_item("p", shape(density.values)?)?;
    if let Some(e) = exact {
        d.set_item("p_st", shape(e)?)?;
    }
    Ok((json(&summary)?, d))
}

/// A Fokker-Planck relaxation from a Gaussian: the summary (with the fitted decay rate) and the
/// recorded moments.
#[pyfunction]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn fp_relax<'py>(
    py: Python<'py>,
    problem: ProblemArgs,
    until: f64,
    dt: f64,
    scheme: &str,
    centre: [f64; 2],
    width: f64,
    every: usize,
) -> PyResult<(String, Bound<'py, PyDict>)> {
    let (g, model) = problem.problem()?.build().map_err(err)?;
    let s = RelaxSettings {
        until,
        dt,
        scheme: choice("scheme", scheme)?,
        centre,
        width,
        every,
    };
    let (summary, q) = py
        .detach(|| fokker_planck::relax(g, &model, &s))
        .map_err(err)?;
    let d = PyDict::new(py);
    for (k, v) in [
        ("t", q.t),
        ("speed2", q.speed2),
        ("var_x", q.var_x),
        ("flatness_x", q.flatness_x),
        ("mean_x", q.mean_x),
        ("fv_mass", q.fv_mass),
        ("l1_to_steady", q.l1_to_steady),
    ] {
        d.set_item(k, arr(py, v))?;
    }
    Ok((json(&summary)?, d))
}

/// A DEM run of a scene (a preset name or TOML file in `scene`, or TOML text in `scene_text`)
/// into `out`, or the continuation of the run in `resume`. The GIL is released while the bed
/// steps; Ctrl-C writes a checkpoint of the current step and raises KeyboardInterrupt (continue
/// with resume=out).
#[pyfunction]
#[pyo3(signature = (scene, scene_text, out, resume, cycles, particles, seed, threads, force))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn dem_run(
    py: Python<'_>,
    scene: Option<String>,
    scene_text: Option<String>,
    out: Option<PathBuf>,
    resume: Option<PathBuf>,
    cycles: Option<f64>,
    particles: Option<usize>,
    seed: Option<u64>,
    threads: Option<usize>,
    force: bool,
) -> PyResult<String> {
    use granvdf::jobs::dem::{self, OpenRun, RunTarget};
    let target = dem_target(resume, scene, scene_text, out, particles, seed)?;
    let resuming = matches!(target, RunTarget::Resume(_));
    let OpenRun {
        dir,
        mut scene,
        fresh,
        lock: _held,
        ..
    } = dem::open_run(target, force && !resuming).map_err(err)?;
    if resuming {
        if let Some(c) = cycles {
            scene.set_cycles(c);
        }
    } else {
        dem::apply_overrides(&mut scene, particles, cycles, seed).map_err(err)?;
        if force {
            scene.build().map_err(err)?; // a bad scene replaces nothing
            granvdf::output::replace_existing(&dir, &["checkpoint.bin", "summary.json"], true)
                .map_err(err)?;
        }
    }
    run_with_signals(py, &dir, &scene, fresh, threads)
}

/// What `dem_run` is asked to do: continue the run in `resume` (no out, particles or seed), or
/// a new run of a scene given by name or file (`scene`) or as TOML text (`scene_text`, with an
/// output folder) into `out`.
fn dem_target(
    resume: Option<PathBuf>,
    scene: Option<String>,
    scene_text: Option<String>,
    out: Option<PathBuf>,
    particles: Option<usize>,
    seed: Option<u64>,
) -> PyResult<granvdf::jobs::dem::RunTarget> {
    use granvdf::jobs::dem::{self, RunTarget};
    Ok(match (resume, scene, scene_text) {
        (Some(d), None, None) => {
            if particles.is_some() || seed.is_some() || out.is_some() {
                return Err(err(
                    "resume continues a run with its own scene: give no out, particles or seed",
                ));
            }
            RunTarget::Resume(d)
        }
        (None, Some(name), None) => RunTarget::New {
            scene: Box::new(dem::load_scene(&name).map_err(err)?),
            out: out.unwrap_or_else(|| dem::default_out(&name)),
        },
        (None, None, Some(text)) => {
            let scene = granvdf_dem::scene::Scene::from_toml(&text)
                .map_err(|e| err(format!("scene: {e}")))?;
            let out =
                out.ok_or_else(|| err("out: a scene given as a dict needs an output folder"))?;
            RunTarget::New {
                scene: Box::new(scene),
                out,
            }
        }
        _ => {
            return Err(err(
                "give one of: a scene (preset, TOML file or dict), or resume=RUN_DIR",
            ))
        }
    })
}

/// Runs the scene into `dir` on a thread of its own with the GIL released, checking for Python
/// signals every 20 ms: a signal (Ctrl-C) stops the run with a checkpoint and is raised.
fn run_with_signals(
    py: Python<'_>,
    dir: &std::path::Path,
    scene: &granvdf_dem::scene::Scene,
    fresh: bool,
    threads: Option<usize>,
) -> PyResult<String> {
    use granvdf::jobs::dem::{self, RunOptions};
    // one flag per call, set from the Python thread when a signal (Ctrl-C) arrives
    let stop: &'static AtomicBool = Box::leak(Box::new(AtomicBool::new(false)));
    let (result, signal) = py.detach(|| {
        std::thread::scope(|sc| {
            let h = sc.spawn(|| {
                let opts = RunOptions {
                    threads,
                    steps: None,
                    on_stage: None,
                    stop: Some(stop),
                };
                dem::run_scene(dir, scene, fresh, opts, &mut |_| {}, &mut |_, _| {})
            });
            let mut signal = None;
            while !h.is_finished() {
                std::thread::sleep(std::time::Duration::from_millis(20));
                if signal.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        stop.store(true, Ordering::Relaxed);
                        signal = Some(e);
                    }
                }
            }
            (h.join().expect("the run thread does not panic"), signal)
        })
    });
    match (result, signal) {
        (_, Some(e)) => Err(e),
        (Ok(summary), None) => json(&summary),
        (Err(e), None) => Err(err(e)),
    }
}

/// A scene as TOML text, checked (it must build): from a preset name or file, or from JSON
/// text of a dict (its keys as in a scene file).
#[pyfunction]
#[pyo3(signature = (scene=None, scene_json=None))]
fn scene_toml(scene: Option<String>, scene_json: Option<String>) -> PyResult<String> {
    let s = match (scene, scene_json) {
        (Some(name), None) => granvdf::jobs::dem::load_scene(&name).map_err(err)?,
        (None, Some(j)) => {
            let v: toml::Value =
                serde_json::from_str(&j).map_err(|e| err(format!("scene: {e}")))?;
            let text = toml::to_string(&v).map_err(|e| err(format!("scene: {e}")))?;
            granvdf_dem::scene::Scene::from_toml(&text).map_err(|e| err(format!("scene: {e}")))?
        }
        _ => return Err(err("give a scene name or a dict")),
    };
    s.build().map_err(|e| err(format!("scene: {e}")))?;
    Ok(s.to_toml())
}

/// The preset names and their one-line descriptions.
#[pyfunction]
fn dem_presets() -> Vec<(String, String)> {
    granvdf_dem::presets::names()
        .into_iter()
        .map(|n| {
            let about = granvdf_dem::presets::about(&n).unwrap_or_default();
            (n.to_string(), about.to_string())
        })
        .collect()
}

fn points(
    t: &[f64],
    d: &[f64],
    sigma_d: &[f64],
    t_err: Option<&[f64]>,
) -> PyResult<Vec<fit::Point>> {
    if t.len() != d.len() || t.len() != sigma_d.len() || t_err.is_some_and(|e| e.len() != t.len()) {
        return Err(err(format!(
            "T, D, sigma_D (and T_err) must have one length: got {}, {}, {}",
            t.len(),
            d.len(),
            sigma_d.len()
        )));
    }
    Ok((0..t.len())
        .map(|k| fit::Point {
            t: t[k],
            t_err: t_err.map_or(0.0, |e| e[k]),
            d: d[k],
            d_err: sigma_d[k],
            group: String::new(),
        })
        .collect())
}

/// D = a sqrt(T) + b ("sqrt") or D = a T^b + c ("power"), weighted by sigma_D (and T_err
/// through the slope with effective_variance): the fit as JSON (params, cov, stderr, chi2, ...).
#[pyfunction]
#[pyo3(signature = (model, t, d, sigma_d, t_err, effective_variance, scale_by_chi2))]
fn fit_law(
    model: &str,
    t: PyReadonlyArray1<'_, f64>,
    d: PyReadonlyArray1<'_, f64>,
    sigma_d: PyReadonlyArray1<'_, f64>,
    t_err: Option<PyReadonlyArray1<'_, f64>>,
    effective_variance: bool,
    scale_by_chi2: bool,
) -> PyResult<String> {
    let te = t_err
        .as_ref()
        .map(|e| e.as_slice())
        .transpose()
        .map_err(err)?;
    let pts = points(
        t.as_slice().map_err(err)?,
        d.as_slice().map_err(err)?,
        sigma_d.as_slice().map_err(err)?,
        te,
    )?;
    let opts = FitOptions {
        effective_variance,
        error_scale: if scale_by_chi2 {
            ErrorScale::ReducedChi2
        } else {
            ErrorScale::Absolute
        },
    };
    let r = match model {
        "sqrt" => fit::fit_sqrt(&pts, &opts),
        "power" => fit::fit_power(&pts, &opts, None),
        other => return Err(err(format!("model = '{other}' is not one of: sqrt, power"))),
    }
    .map_err(err)?;
    json(&r)
}

/// The estimator's settings from the keyword arguments of `infer.km` and `infer.model`.
fn km_settings(
    lags: Vec<usize>,
    bins: usize,
    groups: usize,
    s_max: Option<f64>,
    kernel: Option<f64>,
) -> granvdf::infer::km::KmSettings {
    granvdf::infer::km::KmSettings {
        lags,
        bins,
        groups,
        s_max,
        kernel,
        ..Default::default()
    }
}

/// Kramers-Moyal coefficients by speed of velocities `v` (frames x particles x dim, flattened)
/// sampled every `lag`: the estimate as JSON (each lag's bins and the zero-lag extrapolation).
#[pyfunction]
#[pyo3(signature = (v, frames, particles, dim, lag, lags, bins, groups, s_max, kernel, starts))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn infer_km(
    py: Python<'_>,
    v: PyReadonlyArray1<'_, f64>,
    frames: usize,
    particles: usize,
    dim: usize,
    lag: f64,
    lags: Vec<usize>,
    bins: usize,
    groups: usize,
    s_max: Option<f64>,
    kernel: Option<f64>,
    starts: Option<Vec<bool>>,
) -> PyResult<String> {
    let v = v.as_slice().map_err(err)?;
    let k = granvdf::infer::km::KmSettings {
        starts,
        ..km_settings(lags, bins, groups, s_max, kernel)
    };
    let est = py
        .detach(|| granvdf::infer::km::estimate(v, frames, particles, dim, lag, &k))
        .map_err(err)?;
    json(&est)
}

/// [`infer_km`] and the verdict (with `correct`, on the model corrected for the finite lag),
/// written into the folder `out` as the CLI writes it (km.json, verdict.json, law.csv, figures):
/// a JSON object of "km", "verdict" and "correction" (null without `correct`).
#[pyfunction]
#[pyo3(signature = (v, frames, particles, dim, lag, lags, bins, groups, s_max, kernel, out, correct, force))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn infer_model(
    py: Python<'_>,
    v: PyReadonlyArray1<'_, f64>,
    frames: usize,
    particles: usize,
    dim: usize,
    lag: f64,
    lags: Vec<usize>,
    bins: usize,
    groups: usize,
    s_max: Option<f64>,
    kernel: Option<f64>,
    out: std::path::PathBuf,
    correct: bool,
    force: bool,
) -> PyResult<String> {
    let v = v.as_slice().map_err(err)?;
    let k = km_settings(lags, bins, groups, s_max, kernel);
    let extent = granvdf::infer::Extent::of_flags(true, correct);
    granvdf::output::refuse_existing(&out, "km.json", force).map_err(err)?;
    let got = py
        .detach(|| -> granvdf::Result<_> {
            let _held = granvdf::output::replace_existing(&out, &["km.json"], force)?;
            granvdf::infer::infer_velocities(v, frames, particles, dim, lag, &k, &extent, &out)
        })
        .map_err(err)?;
    json(&serde_json::json!({
        "km": got.km,
        "verdict": got.verdict,
        "correction": got.correction,
    }))
}

/// Every table of the run folder `dir` (cycles, VDFs, msd, series, energy, phase and the
/// structure's tables, those present), read through the library's row structs: a dict of name to
/// {column: float array} in the file's column order.
#[pyfunction]
fn run_tables<'py>(py: Python<'py>, dir: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let tables = py
        .detach(|| granvdf::output::run_folder::read_all_columns(&dir))
        .map_err(err)?;
    let out = PyDict::new(py);
    for (name, cols) in tables {
        let d = PyDict::new(py);
        for (col, values) in cols {
            d.set_item(col, arr(py, values))?;
        }
        out.set_item(name, d)?;
    }
    Ok(out)
}

#[pymodule]
fn _granvdf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GranvdfError", m.py().get_type::<GranvdfError>())?;
    m.add_function(wrap_pyfunction!(langevin_run, m)?)?;
    m.add_function(wrap_pyfunction!(exact_eval, m)?)?;
    m.add_function(wrap_pyfunction!(exact_scalars, m)?)?;
    m.add_function(wrap_pyfunction!(fp_steady, m)?)?;
    m.add_function(wrap_pyfunction!(fp_relax, m)?)?;
    m.add_function(wrap_pyfunction!(dem_run, m)?)?;
    m.add_function(wrap_pyfunction!(scene_toml, m)?)?;
    m.add_function(wrap_pyfunction!(dem_presets, m)?)?;
    m.add_function(wrap_pyfunction!(fit_law, m)?)?;
    m.add_function(wrap_pyfunction!(infer_km, m)?)?;
    m.add_function(wrap_pyfunction!(infer_model, m)?)?;
    m.add_function(wrap_pyfunction!(run_tables, m)?)?;
    Ok(())
}
