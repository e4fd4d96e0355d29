//! Run a preset of the letter's bed, shortened, and print T, K and D with their errors.
//! `cargo run --release --example run_preset [PRESET] [PARTICLES] [CYCLES]`

use granvdf::jobs::dem::{apply_overrides, load_scene, run_scene, RunOptions};

fn main() -> granvdf::Result {
    let args: Vec<String> = std::env::args().collect();
    let preset = args.get(1).map_or("paper/steady-1000-20", String::as_str);
    let particles = args
        .get(2)
        .map_or(Ok(200), |s| s.parse())
        .map_err(|e| format!("PARTICLES: {e}"))?;
    let cycles = args
        .get(3)
        .map_or(Ok(6.0), |s| s.parse())
        .map_err(|e| format!("CYCLES: {e}"))?;
    let mut scene = load_scene(preset)?;
    apply_overrides(&mut scene, Some(particles), Some(cycles), None)?;
    let dir = std::path::PathBuf::from("out/example-run-preset");
    if dir.exists() {
        std::fs::remove_dir_all(&dir)?;
    }
    let s = run_scene(
        &dir,
        &scene,
        true,
        RunOptions::default(),
        &mut |_| {},
        &mut |_, _| {},
    )?;
    let m = &s.measure;
    println!("{preset}, N = {}, {} cycles: T = {:.4} ± {:.4}, K = {:.3} ± {:.3}, D = {:.4} ± {:.4}, steady: {} ({})",
        s.particles, cycles, m.temperature, m.temperature_err, m.flatness, m.flatness_err, m.diffusion, m.diffusion_err, m.steady, m.steady_reason);
    Ok(())
}
