//! One run's row of a sweep's table.csv and table.json: the summary values a sweep compares,
//! read from the typed [`RunSummary`]. The column list is the struct's field list, written once.

use crate::analysis::{Life, Verdict};
use crate::jobs::dem::RunSummary;
use granvdf_dem::Real;
use serde::Serialize;

/// Declares [`SweepRow`] with its fields and where each comes from in a summary (`$s`), and
/// derives the column names from the same list, so a column cannot part from its field.
macro_rules! sweep_row {
    ($s:ident => { $($(#[$doc:meta])* $name:ident: $ty:ty = $get:expr,)* }) => {
        /// The values of one run that `sweep merge` tabulates (same names and units as
        /// summary.json; NaN and absent values become empty cells and JSON null).
        #[derive(Clone, Debug, Default, PartialEq, Serialize)]
        pub struct SweepRow {
            $($(#[$doc])* pub $name: $ty,)*
        }

        impl SweepRow {
            /// The columns of table.csv after the run, its base and the sweep's keys.
            pub const COLUMNS: &'static [&'static str] = &[$(stringify!($name)),*];

            /// The row of a run's summary.
            pub fn of($s: &RunSummary) -> SweepRow {
                SweepRow { $($name: $get,)* }
            }

            /// The row's values in column order, as JSON (non-finite numbers as null).
            pub fn values(&self) -> Vec<(&'static str, serde_json::Value)> {
                vec![$((stringify!($name), serde_json::to_value(&self.$name).unwrap_or_default()),)*]
            }
        }
    };
}

sweep_row!(s => {
    particles: usize = s.particles,
    area_fraction: Real = s.area_fraction,
    seed: u64 = s.seed,
    drive_gamma: Real = s.drive_gamma,
    temperature: Real = s.measure.temperature,
    temperature_err: Real = s.measure.temperature_err,
    temperature_z: Real = s.measure.temperature_z,
    flatness: Real = s.measure.flatness,
    flatness_err: Real = s.measure.flatness_err,
    flatness_last5: Real = s.measure.flatness_last5,
    flatness_last5_err: Real = s.measure.flatness_last5_err,
    flatness_moving: Real = s.measure.flatness_moving,
    flatness_moving_err: Real = s.measure.flatness_moving_err,
    flatness_x: Real = s.measure.flatness_x,
    flatness_x_err: Real = s.measure.flatness_x_err,
    flatness_scaled: Real = s.measure.flatness_scaled,
    flatness_scaled_err: Real = s.measure.flatness_scaled_err,
    flatness_radial: Real = s.measure.flatness_radial,
    flatness_radial_err: Real = s.measure.flatness_radial_err,
    flatness_radial_bin: Real = s.measure.flatness_radial_bin,
    flatness_strobe_min: Real = s.measure.flatness_strobe_min,
    flatness_strobe_min_err: Real = s.measure.flatness_strobe_min_err,
    flatness_strobe_mean: Real = s.measure.flatness_strobe_mean,
    flatness_strobe_mean_err: Real = s.measure.flatness_strobe_mean_err,
    flatness_strobe_max: Real = s.measure.flatness_strobe_max,
    flatness_strobe_max_err: Real = s.measure.flatness_strobe_max_err,
    speed_flatness: Real = s.measure.speed_flatness,
    speed_flatness_err: Real = s.measure.speed_flatness_err,
    diffusion: Real = s.measure.diffusion,
    diffusion_err: Real = s.measure.diffusion_err,
    moving_fraction: Real = s.measure.moving_fraction,
    gamma_eff: Real = s.measure.gamma_eff,
    gamma_eff_err: Real = s.measure.gamma_eff_err,
    noise_v: Real = s.measure.noise_v,
    noise_v_err: Real = s.measure.noise_v_err,
    kick_rate: Real = s.measure.kick_rate,
    kick_rate_err: Real = s.measure.kick_rate_err,
    steady: bool = s.measure.steady,
    steady_verdict: Verdict = s.measure.steady_verdict,
    steady_reason: String = s.measure.steady_reason.clone(),
    life: Life = s.measure.life,
    life_reason: String = s.measure.life_reason.clone(),
    absorbed_at_cycle: Option<usize> = s.measure.absorbed_at_cycle,
    cycles_observed: usize = s.measure.cycles_observed,
    stopped_absorbed: bool = s.measure.stopped_absorbed,
    /// The lid's free fraction and pocket radii (median, 90th percentile, largest; d), for scenes
    /// with scatterers.
    lid_free_fraction: Option<Real> = s.lid.as_ref().map(|l| l.free_fraction),
    lid_pocket_median: Option<Real> = s.lid.as_ref().map(|l| l.pocket_quantiles[1]),
    lid_pocket_p90: Option<Real> = s.lid.as_ref().map(|l| l.pocket_quantiles[2]),
    lid_pocket_max: Option<Real> = s.lid.as_ref().map(|l| l.pocket_max),
    /// The statistics window [t0, t_end] (time units).
    window: [Real; 2] = s.measure.window,
    steps_per_second: Real = s.steps_per_second,
    wall_seconds: Real = s.wall_seconds,
});
