//! A Coulomb-friction Langevin ensemble in d = 1, 2, 3 against the exact stationary moments.
//! `cargo run --release --example langevin_vs_exact`

use granvdf::jobs::ensemble::{run_ensemble, EnsembleSettings};

fn main() -> granvdf::Result {
    for dim in 1..=3 {
        let dir = std::env::temp_dir().join(format!("granvdf-example-lv-{dim}"));
        let _ = std::fs::remove_dir_all(&dir);
        let settings = EnsembleSettings {
            dim,
            particles: 100_000,
            steps: 2000,
            ..Default::default()
        };
        let (s, _histogram) = run_ensemble(settings.job(None, dir), &|_| {})?;
        println!(
            "d = {dim}: <u_x^2> = {:.4} ± {:.4} (exact {:.4}), K = {:.4} ± {:.4} (exact {:.4})",
            s.var_component,
            s.var_component_err,
            s.var_component_exact.unwrap_or(f64::NAN),
            s.flatness,
            s.flatness_err,
            s.flatness_exact.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}
