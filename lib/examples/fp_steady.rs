//! The Fokker-Planck steady state on the radial grid in d = 1, 2, 3, against P_st.
//! `cargo run --release --example fp_steady`

use granvdf::jobs::fokker_planck::solve_steady;
use granvdf_langevin::fp::{FpModel, Friction, Grid};

fn main() -> granvdf::Result {
    for dim in 1..=3 {
        let grid = Grid::Radial {
            dim,
            cells: 400,
            extent: 40.0,
        };
        let model = FpModel::with_friction(Friction::Coulomb { gamma: 1.0 }, 1.0)?;
        let dir = std::env::temp_dir().join(format!("granvdf-example-fp-{dim}"));
        let (s, _density) = solve_steady(grid, &model, false, &dir)?;
        println!(
            "d = {dim}: flatness {:.6} (exact {}), L1 error {:.2e}",
            s.flatness[0],
            s.flatness_exact.unwrap_or(f64::NAN),
            s.l1_error.unwrap_or(f64::NAN)
        );
    }
    Ok(())
}
