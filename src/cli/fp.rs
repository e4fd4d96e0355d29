//! `granvdf fp ...`: the velocity-space Fokker-Planck solver (steady state, relaxation, benchmark).

use crate::fokker_planck::solve_steady;
use crate::output::{ensure_dir, refuse_existing, write_atomic, write_json};
use crate::Result;
use clap::{Args, Subcommand, ValueEnum};
use granvdf_langevin::fp::*;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Subcommand)]
pub enum FpCmd {
    /// Steady state of the velocity-space Fokker-Planck equation (summary.json, density.csv).
    Steady(SteadyArgs),
    /// Relaxation from an initial density (moments.csv, summary.json with the fitted decay rate).
    Relax(RelaxArgs),
    /// Timings: 1D line with 1e5 cells, 2D square with 512 x 512 cells (one JSON line).
    Bench(BenchArgs),
}

#[derive(Clone, Copy, ValueEnum)]
pub enum GridKind {
    Line,
    Radial,
    Cartesian,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum FrictionKind {
    Coulomb,
    Smoothed,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum RuleKind {
    EdgeMean,
    Midpoint,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SchemeKind {
    Be,
    Cn,
}

#[derive(Args, Clone)]
pub struct ProblemArgs {
    /// Dimension of velocity space (1 on the line, 2 on the square, 1-3 radial).
    #[arg(long, default_value_t = 2)]
    dim: usize,
    /// Friction gamma (g).
    #[arg(long, default_value_t = 1.0)]
    gamma: f64,
    /// Noise strength D.
    #[arg(long, default_value_t = 1.0)]
    noise: f64,
    /// Intervals per axis.
    #[arg(long, default_value_t = 400)]
    cells: usize,
    /// Half-width / outer radius of the domain; default 40 D / gamma (cartesian: 30 D / gamma).
    #[arg(long)]
    extent: Option<f64>,
    /// Grid: line (d = 1), radial (isotropic, d = 1..3), cartesian (d = 2).
    #[arg(long, value_enum, default_value = "radial")]
    grid: GridKind,
    /// Friction law.
    #[arg(long, value_enum, default_value = "coulomb")]
    friction: FrictionKind,
    /// Smoothing speed eps of the smoothed friction gamma tanh(|u|/eps).
    #[arg(long, default_value_t = 0.1)]
    eps: f64,
    /// Edge drift rule.
    #[arg(long, value_enum, default_value = "edge-mean")]
    rule: RuleKind,
    /// External acceleration (x, y) (Cartesian grid; line uses x).
    #[arg(long, num_args = 2, default_values_t = [0.0, 0.0])]
    external: Vec<f64>,
    /// Output folder.
    #[arg(long, default_value = "out/fp")]
    out: PathBuf,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct SteadyArgs {
    #[command(flatten)]
    p: ProblemArgs,
    /// Start the square's iterative solve from a flat density (no Gibbs guess).
    #[arg(long)]
    flat_start: bool,
    /// Do not print the summary (it is in DIR/summary.json).
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct RelaxArgs {
    #[command(flatten)]
    p: ProblemArgs,
    /// Final time.
    #[arg(long, default_value_t = 30.0)]
    until: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01)]
    dt: f64,
    /// Time scheme.
    #[arg(long, value_enum, default_value = "cn")]
    scheme: SchemeKind,
    /// Centre (x, y) of the Gaussian initial density.
    #[arg(long, num_args = 2, default_values_t = [0.0, 0.0])]
    centre: Vec<f64>,
    /// Width of the Gaussian initial density.
    #[arg(long, default_value_t = 0.5)]
    width: f64,
    /// Record every this many steps.
    #[arg(long, default_value_t = 10)]
    every: usize,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Repetitions (the best is reported).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
}

pub fn run(c: FpCmd) -> Result {
    match c {
        FpCmd::Steady(a) => steady(a),
        FpCmd::Relax(a) => relax(a),
        FpCmd::Bench(a) => bench(a),
    }
}

fn build(p: &ProblemArgs) -> Result<(Grid, FpModel)> {
    let a = p.gamma / p.noise;
    let grid = match p.grid {
        GridKind::Line if p.dim != 1 => {
            return Err(format!(
                "--grid line needs --dim 1 (got {}); use --grid radial",
                p.dim
            )
            .into())
        }
        GridKind::Cartesian if p.dim != 2 => {
            return Err(format!("--grid cartesian needs --dim 2 (got {})", p.dim).into())
        }
        GridKind::Line => Grid::Line {
            cells: p.cells,
            extent: p.extent.unwrap_or(40.0 / a),
        },
        GridKind::Radial => Grid::Radial {
            dim: p.dim,
            cells: p.cells,
            extent: p.extent.unwrap_or(40.0 / a),
        },
        GridKind::Cartesian => Grid::Cartesian {
            cells: p.cells,
            extent: p.extent.unwrap_or(30.0 / a),
        },
    };
    let friction = match p.friction {
        FrictionKind::Coulomb => Friction::Coulomb { gamma: p.gamma },
        FrictionKind::Smoothed => Friction::Smoothed {
            gamma: p.gamma,
            eps: p.eps,
        },
    };
    let mut model = FpModel::with_friction(friction, p.noise)?;
    model.rule = match p.rule {
        RuleKind::EdgeMean => EdgeRule::EdgeMean,
        RuleKind::Midpoint => EdgeRule::Midpoint,
    };
    model.external = [p.external[0], p.external[1]];
    grid.validate()?;
    Ok((grid, model))
}

fn steady(a: SteadyArgs) -> Result {
    refuse_existing(&a.p.out, "summary.json")?;
    let (grid, model) = build(&a.p)?;
    let summary = solve_steady(grid, &model, a.flat_start, &a.p.out)?;
    if !a.quiet {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(&summary)?)?
        );
    }
    Ok(())
}

fn relax(a: RelaxArgs) -> Result {
    refuse_existing(&a.p.out, "summary.json")?;
    let (grid, model) = build(&a.p)?;
    for (flag, v) in [("--dt", a.dt), ("--until", a.until), ("--width", a.width)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("{flag} = {v} is out of range: must be > 0 and finite").into());
        }
    }
    if a.every == 0 {
        return Err(
            "--every = 0 is out of range: must be >= 1 (record every this many steps)".into(),
        );
    }
    let steady = steady_state(grid, &model, &SteadyOptions::default())?.density;
    let sm = steady.moments();
    let axis = grid.axis();
    let w = a.width;
    let mut p0: Vec<f64> = (0..grid.len())
        .map(|k| {
            let u = grid.point(&axis, k);
            let (dx, dy) = (u[0] - a.centre[0], u[1] - a.centre[1]);
            (-(dx * dx + dy * dy) / (2.0 * w * w)).exp()
        })
        .collect();
    let m0 = Density {
        grid,
        values: p0.clone(),
    }
    .fv_mass();
    p0.iter_mut().for_each(|p| *p /= m0);
    let scheme = match a.scheme {
        SchemeKind::Be => TimeScheme::BackwardEuler,
        SchemeKind::Cn => TimeScheme::CrankNicolson { startup: 2 },
    };
    let mut r = Relaxation::new(grid, &model, p0, scheme, a.dt)?;
    let mut csv = String::from("t,speed2,var_x,flatness_x,mean_x,fv_mass,l1_to_steady\n");
    let (mut t, mut dev) = (Vec::new(), Vec::new());
    let t0 = Instant::now();
    r.run_until(a.until, a.every, |s| {
        let d = s.density();
        let m = d.moments();
        let l1: f64 = d
            .values
            .iter()
            .zip(&steady.values)
            .zip(&grid.control_volumes())
            .map(|((p, q), v)| v * (p - q).abs())
            .sum();
        csv.push_str(&format!(
            "{},{:e},{:e},{:e},{:e},{:.17e},{:e}\n",
            s.time,
            m.speed2,
            m.var_component[0],
            m.flatness[0],
            m.mean_component[0],
            d.fv_mass(),
            l1
        ));
        t.push(s.time);
        dev.push((m.speed2 - sm.speed2).abs());
    })?;
    let seconds = t0.elapsed().as_secs_f64();
    let fit = fit_decay_rate(&t, &dev, 1e-10 * sm.speed2);
    let edge = a.p.gamma * a.p.gamma / (4.0 * a.p.noise);
    ensure_dir(&a.p.out)?;
    write_atomic(&a.p.out.join("moments.csv"), csv.as_bytes())?;
    let summary = json!({
        "grid": crate::fokker_planck::GridSummary::of(&grid), "cells": grid.cells(), "dt": a.dt, "until": a.until,
        "steps": r.steps, "seconds": seconds, "iterations": r.iterations,
        "decay_rate": fit.map(|f| f.rate), "fit_window": fit.map(|f| [f.t_start, f.t_end]),
        "fit_points": fit.map(|f| f.points), "fit_quantity": "|<|u|^2>(t) - <|u|^2>_steady|",
        "continuum_edge": edge,
        "box_rate_line_even": matches!(grid, Grid::Line { .. }).then(|| box_relaxation_rate(a.p.gamma, a.p.noise, grid.extent())),
        "steady_speed2": sm.speed2, "steady_flatness": sm.flatness,
    });
    write_json(&a.p.out.join("summary.json"), &summary)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

fn best_of<T>(repeat: usize, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeat.max(1) {
        let t0 = Instant::now();
        let v = f()?;
        best = best.min(t0.elapsed().as_secs_f64());
        out = Some(v);
    }
    Ok((best, out.expect("at least one repetition")))
}

fn bench(a: BenchArgs) -> Result {
    let model = FpModel::coulomb(1.0, 1.0)?;
    let line = Grid::Line {
        cells: 100_000,
        extent: 40.0,
    };
    let (t_rec, _) = best_of(a.repeat, || {
        Ok(steady_state(line, &model, &SteadyOptions::default())?)
    })?;
    let thomas = SteadyOptions {
        line_method: LineMethod::Thomas,
        ..Default::default()
    };
    let (t_tho, _) = best_of(a.repeat, || Ok(steady_state(line, &model, &thomas)?))?;
    let sq = Grid::Cartesian {
        cells: 512,
        extent: 30.0,
    };
    let mut runs = Vec::new();
    for (name, rule, guess) in [
        ("edge_mean_flat_start", EdgeRule::EdgeMean, Guess::Flat),
        ("midpoint_flat_start", EdgeRule::Midpoint, Guess::Flat),
        ("midpoint_gibbs_start", EdgeRule::Midpoint, Guess::Gibbs),
        ("edge_mean_gibbs_start", EdgeRule::EdgeMean, Guess::Gibbs),
    ] {
        let m = FpModel {
            rule,
            ..model.clone()
        };
        let opts = SteadyOptions {
            guess,
            ..Default::default()
        };
        let (t, st) = best_of(a.repeat, || Ok(steady_state(sq, &m, &opts)?))?;
        runs.push(json!({"case": name, "seconds": t, "iterations": st.iterations, "relative_residual": st.relative_residual}));
    }
    let out = json!({
        "threads": 1, "repeat": a.repeat,
        "line_1e5_recursion_seconds": t_rec, "line_1e5_thomas_seconds": t_tho, "line_target_seconds": 5e-3,
        "cartesian_512": runs, "cartesian_target_seconds": 1.0,
        "note": "seconds include assembly; best of `repeat`",
    });
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}
