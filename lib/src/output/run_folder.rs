//! The tables of a run folder, each written and read through one row struct: cycles.csv,
//! vdf_h.csv, vdf_z.csv, msd.csv, phase.csv and series.csv. A row's fields are its columns (the
//! reader matches them by the header's names, so a renamed field that the writer's columns do not
//! follow fails the round-trip test, not a figure at run time); each row writes itself in its
//! file's number formats. summary.json is [`crate::jobs::dem::RunSummary`]'s.

use granvdf_dem::checkpoint::write_atomic;
use granvdf_dem::{DemError, Real};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A table of a run folder: its file, what it holds, its columns and how a row is written.
pub trait Table: DeserializeOwned {
    /// The file's name in a run folder.
    const FILE: &'static str;
    /// What the table is (the `#` lines above the columns).
    const ABOUT: &'static str;
    /// Each column's name (the row's field) and meaning with its unit, in order.
    const COLUMNS: &'static [(&'static str, &'static str)];
    /// The row as a CSV line with its newline, in the file's number formats.
    fn line(&self) -> String;

    /// The file's head: the `#` lines and the header row.
    fn head() -> String {
        crate::output::csv_head(Self::ABOUT, Self::COLUMNS)
    }
}

/// Writes `rows` as `R`'s file in `dir` (atomically).
pub fn write_table<R: Table>(dir: &Path, rows: &[R]) -> Result<(), DemError> {
    let mut s = R::head();
    rows.iter().for_each(|r| s.push_str(&r.line()));
    write_atomic(&dir.join(R::FILE), s.as_bytes())
}

/// Reads `R`'s file in `dir`; an error names the file and the line.
pub fn read_table<R: Table>(dir: &Path) -> crate::Result<Vec<R>> {
    let p = dir.join(R::FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let rows = crate::output::csv::reader(&text)
        .deserialize::<R>()
        .collect::<Result<Vec<R>, _>>()
        .map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(rows)
}

/// A block of cycles.csv: a drive cycle (2 time units when the box is still), pooled over its
/// samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleRow {
    pub block: usize,
    pub t_start: Real,
    pub temperature: Real,
    pub flatness: Real,
    pub speed_flatness: Real,
    pub moving_fraction: Real,
    pub temperature_z: Real,
    pub in_window: u8,
    pub flatness_moving: Real,
    pub flatness_scaled: Real,
    pub flatness_radial: Real,
}

impl Table for CycleRow {
    const FILE: &'static str = "cycles.csv";
    const ABOUT: &'static str = "granvdf cycles.csv: statistics per block (a drive cycle; 2 time units when the box is still),\npooled over the samples in the block; the jackknife errors of summary.json are over these blocks.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("block", "block index from t = 0"),
        ("t_start", "start of the block, sqrt(d/g)"),
        ("temperature", "T = m <v_x^2> (x and y pooled), m g d"),
        ("flatness", "K = <v_x^4>/<v_x^2>^2 (x and y pooled)"),
        (
            "speed_flatness",
            "<|v|^4>/<|v|^2>^2 of the horizontal speed",
        ),
        (
            "moving_fraction",
            "share of spheres with |v_h| above the rest threshold",
        ),
        ("temperature_z", "m <v_z^2>, m g d"),
        ("in_window", "1 if the block is in the statistics window"),
        ("flatness_moving", "K of the moving spheres only"),
        (
            "flatness_scaled",
            "mean over the block's snapshots of their own K",
        ),
        (
            "flatness_radial",
            "radial-profile K_r = <c^3><c^-1>/<c>^2, bins of 0.1 in c",
        ),
    ];
    fn line(&self) -> String {
        format!(
            "{},{:.4},{:.6e},{:.5},{:.5},{:.4},{:.6e},{},{:.5},{:.5},{:.5}\n",
            self.block,
            self.t_start,
            self.temperature,
            self.flatness,
            self.speed_flatness,
            self.moving_fraction,
            self.temperature_z,
            self.in_window,
            self.flatness_moving,
            self.flatness_scaled,
            self.flatness_radial
        )
    }
}

/// A bin of vdf_h.csv: the horizontal VDF of the window in c = v / sqrt(<v_x^2>).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VdfHRow {
    pub c_lo: Real,
    pub c_hi: Real,
    pub c: Real,
    pub density: Real,
    pub count: Real,
}

impl Table for VdfHRow {
    const FILE: &'static str = "vdf_h.csv";
    const ABOUT: &'static str = "granvdf vdf_h.csv: the horizontal VDF in the statistics window (v_x and v_y of every sphere\nat every sample), scaled: c = v / sqrt(<v_x^2>). Logarithmic bins; the density integrates to\nthe share of samples inside the bins (1 minus summary.json's vdf_h_below_first_bin for spheres\nat rest below the smallest |c|).";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("c_lo", "lower edge of the bin in c (dimensionless)"),
        ("c_hi", "upper edge of the bin in c"),
        ("c", "centre of the bin"),
        (
            "density",
            "samples in the bin / (all samples x bin width): probability density of c",
        ),
        ("count", "samples in the bin"),
    ];
    fn line(&self) -> String {
        format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{}\n",
            self.c_lo, self.c_hi, self.c, self.density, self.count
        )
    }
}

/// A bin of vdf_z.csv: the vertical VDF of the window, unscaled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VdfZRow {
    pub vz_lo: Real,
    pub vz_hi: Real,
    pub density: Real,
    pub count: Real,
}

impl Table for VdfZRow {
    const FILE: &'static str = "vdf_z.csv";
    const ABOUT: &'static str = "granvdf vdf_z.csv: the vertical VDF in the statistics window, unscaled; the density\nintegrates to the share of samples inside the range.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("vz_lo", "lower edge of the bin, sqrt(g d)"),
        ("vz_hi", "upper edge of the bin, sqrt(g d)"),
        (
            "density",
            "samples in the bin / (all samples x bin width), 1/sqrt(g d)",
        ),
        ("count", "samples in the bin"),
    ];
    fn line(&self) -> String {
        format!(
            "{:.4},{:.4},{:.6e},{}\n",
            self.vz_lo, self.vz_hi, self.density, self.count
        )
    }
}

/// A lag of msd.csv: the horizontal mean squared displacement of the window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MsdRow {
    pub tau: Real,
    pub msd: Real,
}

impl Table for MsdRow {
    const FILE: &'static str = "msd.csv";
    const ABOUT: &'static str = "granvdf msd.csv: horizontal mean squared displacement in the window (unwrapped), averaged\nover spheres and time origins; D of summary.json is its slope / 4 at long lags.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("tau", "lag, sqrt(d/g)"),
        ("msd", "<|r_h(t + tau) - r_h(t)|^2>, d^2"),
    ];
    fn line(&self) -> String {
        format!("{:.5},{:.8e}\n", self.tau, self.msd)
    }
}

/// A drive-phase bin of phase.csv (with `output.phase_bins`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseRow {
    pub phase_lo: Real,
    pub phase_hi: Real,
    pub temperature: Real,
    pub flatness: Real,
    pub moving_fraction: Real,
    pub gamma_eff: Real,
    pub gamma_eff_err: Real,
    pub noise_v: Real,
    pub noise_v_err: Real,
}

impl Table for PhaseRow {
    const FILE: &'static str = "phase.csv";
    const ABOUT: &'static str =
        "granvdf phase.csv: stroboscopic statistics in the window, by phase of the drive (0..1).";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("phase_lo", "lower edge of the phase bin (cycles)"),
        ("phase_hi", "upper edge of the phase bin (cycles)"),
        ("temperature", "T = m <v_x^2> at that phase, m g d"),
        ("flatness", "K = <v_x^4>/<v_x^2>^2 at that phase"),
        ("moving_fraction", "share of spheres moving at that phase"),
        (
            "gamma_eff",
            "-<dv . v/|v|>/tau of the moving spheres, increments starting at that phase, g",
        ),
        ("gamma_eff_err", "its jackknife error over cycles"),
        (
            "noise_v",
            "<dv_perp^2>/(2 tau), the same increments, g^2 d / sqrt(d/g)",
        ),
        ("noise_v_err", "its jackknife error over cycles"),
    ];
    fn line(&self) -> String {
        format!(
            "{:.4},{:.4},{:.6e},{:.5},{:.4},{:.5},{:.5},{:.5},{:.5}\n",
            self.phase_lo,
            self.phase_hi,
            self.temperature,
            self.flatness,
            self.moving_fraction,
            self.gamma_eff,
            self.gamma_eff_err,
            self.noise_v,
            self.noise_v_err
        )
    }
}

/// A sample of series.csv (streamed during the run: one line per sample, all spheres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleRow {
    pub time: Real,
    pub temperature: Real,
    pub flatness: Real,
    pub speed_flatness: Real,
    pub moving_fraction: Real,
    pub temperature_z: Real,
}

impl Table for SampleRow {
    const FILE: &'static str = "series.csv";
    const ABOUT: &'static str =
        "granvdf series.csv: one line per sample (every output.sample_interval), all spheres.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("time", "t, sqrt(d/g)"),
        ("temperature", "T = m <v_x^2> (x and y pooled), m g d"),
        ("flatness", "K = <v_x^4>/<v_x^2>^2"),
        ("speed_flatness", "<|v_h|^4>/<|v_h|^2>^2"),
        ("moving_fraction", "share of spheres moving"),
        ("temperature_z", "m <v_z^2>, m g d"),
    ];
    fn line(&self) -> String {
        format!(
            "{:.6},{:.8e},{:.6},{:.6},{:.6},{:.8e}\n",
            self.time,
            self.temperature,
            self.flatness,
            self.speed_flatness,
            self.moving_fraction,
            self.temperature_z
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes `rows` as `R`'s file in a folder of its own, reads it back and checks that the lines
    /// come back the same (the numbers as the file's formats round them) and that the header is
    /// the row's fields: a field renamed without its column fails here.
    fn round_trip<R: Table + PartialEq + std::fmt::Debug + Serialize>(rows: Vec<R>) {
        let dir = std::env::temp_dir().join(format!(
            "granvdf-run-folder-{}-{}",
            std::process::id(),
            R::FILE
        ));
        std::fs::create_dir_all(&dir).unwrap();
        write_table(&dir, &rows).unwrap();
        let back: Vec<R> = read_table(&dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let again: Vec<String> = back.iter().map(|r| r.line()).collect();
        let lines: Vec<String> = rows.iter().map(|r| r.line()).collect();
        assert_eq!(again, lines, "{}", R::FILE);
        let mut fields: Vec<String> = serde_json::to_value(&rows[0])
            .unwrap()
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect();
        fields.sort();
        let mut cols: Vec<String> = R::COLUMNS.iter().map(|c| c.0.to_string()).collect();
        cols.sort();
        assert_eq!(fields, cols, "{}", R::FILE);
    }

    /// A number with many digits, for the formats' rounding.
    fn x(k: f64) -> f64 {
        0.1 + k * 1.234567
    }

    /// The table reads back what it wrote, NaN and infinities included, under its row's fields.
    #[test]
    fn cycles_reads_back_what_it_wrote() {
        round_trip(vec![CycleRow {
            block: 3,
            t_start: x(1.0),
            temperature: x(2.0),
            flatness: f64::NAN,
            speed_flatness: x(3.0),
            moving_fraction: x(4.0),
            temperature_z: x(5.0),
            in_window: 1,
            flatness_moving: f64::INFINITY,
            flatness_scaled: x(6.0),
            flatness_radial: x(7.0),
        }]);
    }

    /// The table reads back what it wrote, NaN and infinities included, under its row's fields.
    #[test]
    fn vdf_h_reads_back_what_it_wrote() {
        round_trip(vec![VdfHRow {
            c_lo: -x(1.0),
            c_hi: x(2.0),
            c: x(3.0),
            density: 1e-9,
            count: 12.0,
        }]);
    }

    /// The table reads back what it wrote, NaN and infinities included, under its row's fields.
    #[test]
    fn vdf_z_reads_back_what_it_wrote() {
        round_trip(vec![VdfZRow {
            vz_lo: -x(1.0),
            vz_hi: x(2.0),
            density: 0.5,
            count: 0.0,
        }]);
    }

    /// The table reads back what it wrote, NaN and infinities included, under its row's fields.
    #[test]
    fn msd_reads_back_what_it_wrote() {
        round_trip(vec![MsdRow {
            tau: x(1.0),
            msd: x(2.0),
        }]);
    }

    /// The table reads back what it wrote, NaN and infinities included, under its row's fields.
    #[test]
    fn phase_reads_back_what_it_wrote() {
        round_trip(vec![PhaseRow {
            phase_lo: 0.0,
            phase_hi: 0.125,
            temperature: x(1.0),
            flatness: x(2.0),
            moving_fraction: x(3.0),
            gamma_eff: f64::NAN,
            gamma_eff_err: f64::NAN,
            noise_v: x(4.0),
            noise_v_err: x(5.0),
        }]);
    }

    /// The table reads back what it wrote, NaN and infinities included, under its row's fields.
    #[test]
    fn samples_reads_back_what_it_wrote() {
        round_trip(vec![SampleRow {
            time: x(1.0),
            temperature: x(2.0),
            flatness: x(3.0),
            speed_flatness: x(4.0),
            moving_fraction: x(5.0),
            temperature_z: x(6.0),
        }]);
    }
}
