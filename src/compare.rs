//! `granvdf compare RUN_DIR`: the Coulomb-Langevin models at the run's measured coefficients
//! against the run (see [`granvdf::fit::compare`]).

use crate::interop::{settings_of, Window};
use clap::Args;
use granvdf::output::{refuse_existing, replace_existing};
use granvdf::Result;
use std::path::PathBuf;

#[derive(Args)]
pub struct CompareArgs {
    /// A run folder with a dump at a fine interval (output.dump_interval, e.g. 0.05), or a
    /// LAMMPS dump with --scene.
    input: PathBuf,
    /// The scene of a LAMMPS dump (preset or file).
    #[arg(long)]
    scene: Option<String>,
    /// Time step (sqrt(d/g)) of a LAMMPS dump without a scene.
    #[arg(long, default_value_t = 1e-4)]
    dt: f64,
    /// Statistics window START:END in drive cycles, instead of the scene's.
    #[arg(long, value_parser = crate::interop::parse_window)]
    window: Option<Window>,
    /// The kick threshold of the kicked model, |dv_h| between frames (0.05, 0.1, 0.2 or 0.4).
    #[arg(long, default_value_t = 0.1)]
    threshold: f64,
    /// Output folder (default out/compare-NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an earlier comparison there.
    #[arg(long)]
    force: bool,
}

pub fn run(a: CompareArgs) -> Result {
    let out = crate::interop::out_or_default(&a.out, "compare", Some(&a.input));
    refuse_existing(&out, "compare.json", a.force)?;
    let s = settings_of(Some(&a.input), a.scene.as_deref(), a.dt, a.window)?;
    let _held = replace_existing(&out, &["compare.json", "summary.json"], a.force)?;
    let r = granvdf::fit::compare::compare(&s, &out, a.threshold)?;
    println!("{}", granvdf::fit::compare::markdown(&r));
    eprintln!(
        "granvdf: wrote {}/{{compare.json, compare.md, compare_vdf.png}}",
        out.display()
    );
    Ok(())
}
