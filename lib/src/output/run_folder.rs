//! The tables of a run folder, each written and read through one row struct: cycles.csv,
//! vdf_h.csv, vdf_z.csv, msd.csv, phase.csv, series.csv, energy.csv and the structure's gr.csv,
//! walls.csv, sk.csv and structure_series.csv. A row's fields are its columns (the
//! reader matches them by the header's names, so a renamed field that the writer's columns do not
//! follow fails the round-trip test, not a figure at run time); each row writes itself in its
//! file's number formats. summary.json is [`crate::jobs::dem::RunSummary`]'s.

use crate::analysis::structure::{CorrBin, SeriesRow, SkBin, WallBin};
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

/// gr.csv, a row per bin of the structure report: g(r) and the velocity correlations at r.
impl Table for CorrBin {
    const FILE: &'static str = "gr.csv";
    const ABOUT: &'static str = "granvdf gr.csv: horizontal pair correlation and velocity correlations in the window, edge-corrected\nfor the rectangle the centres reach (uniform independent positions give g = 1 at every r).";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("r", "bin centre, d"),
        ("pairs", "pairs counted in the bin (all frames)"),
        ("g", "g(r)"),
        ("g_err", "its Poisson error"),
        ("vv", "<v_i . v_j> / <|v|^2> of the pairs at r (horizontal)"),
        ("vl", "longitudinal part <v_i,r v_j,r> / (<|v|^2>/2)"),
        ("vt", "transverse part / (<|v|^2>/2)"),
    ];
    fn line(&self) -> String {
        format!(
            "{:.4},{},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            self.r, self.pairs, self.g, self.g_err, self.vv, self.vl, self.vt
        )
    }
}

/// walls.csv, a row per bin of the structure report: density and temperature at a distance
/// from the nearest side wall.
impl Table for WallBin {
    const FILE: &'static str = "walls.csv";
    const ABOUT: &'static str = "granvdf walls.csv: density and temperature against the distance of the centre from the nearest\nside wall (from the closest a centre can come), against their means over the box.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("distance", "bin centre, d"),
        ("samples", "sphere-samples in the bin"),
        ("density_ratio", "density / mean density"),
        ("temperature_ratio", "<|v|^2> / mean <|v|^2>"),
    ];
    fn line(&self) -> String {
        format!(
            "{:.3},{},{:.6},{:.6}\n",
            self.distance, self.samples, self.density_ratio, self.temperature_ratio
        )
    }
}

/// sk.csv, a row per wavenumber of the structure report: S(k) at |k|.
impl Table for SkBin {
    const FILE: &'static str = "sk.csv";
    const ABOUT: &'static str = "granvdf sk.csv: the structure factor S(k) = <|rho_k|^2>/N at the smallest wavenumbers of the region\nthe centres reach (k = 2 pi (n_x/lx, n_y/ly)); independent positions give 1.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("k", "|k|, 1/d"),
        (
            "s",
            "S(k), averaged over the modes of this |k| and the frames",
        ),
        ("modes", "modes (n_x, n_y) of this |k|"),
    ];
    fn line(&self) -> String {
        format!("{:.5},{:.6},{}\n", self.k, self.s, self.modes)
    }
}

/// structure_series.csv, a row per block of the structure series (its density maps are drawn,
/// not tabulated).
impl Table for SeriesRow {
    const FILE: &'static str = "structure_series.csv";
    const ABOUT: &'static str = "granvdf structure_series.csv: the spatial structure block by block (a drive cycle; 2 time units\nwhen the box is still) over the whole run, the free cooling after a stop included.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("block", "block index from t = 0"),
        ("t_start", "start of the block, sqrt(d/g)"),
        ("frames", "frames in the block"),
        (
            "density_variance_ratio",
            "variance of the cell counts / mean (1: Poisson)",
        ),
        ("mean_flow_over_thermal", "|mean velocity| / sqrt(<|v|^2>)"),
        (
            "cell_flow_rms_over_thermal",
            "rms of the cells' mean velocity / sqrt(<|v|^2>)",
        ),
        (
            "largest_cluster_fraction",
            "largest cluster of spheres within 1.1 d / all spheres",
        ),
        (
            "velocity_correlation_length",
            "where <v.v>(r)/<v^2> falls below 1/e, d (NaN: beyond r_max)",
        ),
        (
            "velocity_decay_length",
            "xi of <v.v>(r)/<v^2> = A exp(-r/xi) over shells 1 d wide at 1-20 d, d",
        ),
        (
            "density_decay_length",
            "xi of g(r) - 1 = A exp(-r/xi) over shells 1 d wide at 2-20 d, d",
        ),
        ("velocity_at_5", "<v.v>(r)/<v^2> in the shell at 5 d"),
        ("g_peak", "largest g(r) over bins of 100 pairs or more"),
        (
            "s_k_min",
            "structure factor at the smallest k (1: independent positions)",
        ),
    ];
    fn line(&self) -> String {
        format!(
            "{},{:.4},{},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.5},{:.5},{:.5}\n",
            self.block,
            self.t_start,
            self.frames,
            self.density_variance_ratio,
            self.mean_flow_over_thermal,
            self.cell_flow_rms_over_thermal,
            self.largest_cluster_fraction,
            self.velocity_correlation_length,
            self.velocity_decay_length,
            self.density_decay_length,
            self.velocity_at_5,
            self.g_peak,
            self.s_k_min
        )
    }
}

/// A line of energy.csv: the energy budget of the mobile spheres at a step (streamed as the run
/// goes, every `output.energy_interval`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyRow {
    pub step: u64,
    pub time: Real,
    pub box_z: Real,
    pub translational: Real,
    pub rotational: Real,
    pub gravitational: Real,
    pub elastic: Real,
    pub temperature_h: Real,
}

impl Table for EnergyRow {
    const FILE: &'static str = "energy.csv";
    const ABOUT: &'static str =
        "granvdf energy.csv: energies of the mobile spheres every output.energy_interval, m g d.";
    const COLUMNS: &'static [(&'static str, &'static str)] = &[
        ("step", "time step"),
        ("time", "t, sqrt(d/g)"),
        ("box_z", "height of the box floor (the drive), d"),
        ("translational", "sum of m v^2 / 2"),
        ("rotational", "sum of I w^2 / 2"),
        ("gravitational", "sum of m g z"),
        ("elastic", "energy in the normal springs of the contacts"),
        ("temperature_h", "T = m <v_x^2> at this step"),
    ];
    fn line(&self) -> String {
        format!(
            "{},{:.6},{:.6},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}\n",
            self.step,
            self.time,
            self.box_z,
            self.translational,
            self.rotational,
            self.gravitational,
            self.elastic,
            self.temperature_h
        )
    }
}

/// One table of a run folder as columns: its name (the file without `.csv`) and each column's
/// name and values (empty and non-finite cells as NaN), in the file's order.
pub type Columns = (&'static str, Vec<(&'static str, Vec<f64>)>);

/// Every table present in the run folder `dir`, read through its row struct, as columns (what
/// Python's `load` returns); an error names the file and the line.
pub fn read_all_columns(dir: &Path) -> crate::Result<Vec<Columns>> {
    fn columns<R: Table + Serialize>(dir: &Path, out: &mut Vec<Columns>) -> crate::Result<()> {
        if !dir.join(R::FILE).exists() {
            return Ok(());
        }
        let rows: Vec<R> = read_table(dir)?;
        // each row's fields in their own text (shortest round trip, inf and NaN kept), then as
        // numbers under the columns' names
        let mut cols: Vec<(&'static str, Vec<f64>)> = R::COLUMNS
            .iter()
            .map(|c| (c.0, Vec::with_capacity(rows.len())))
            .collect();
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        for r in &rows {
            w.serialize(r).map_err(|e| format!("{}: {e}", R::FILE))?;
        }
        let text = w.into_inner().map_err(|e| format!("{}: {e}", R::FILE))?;
        for line in String::from_utf8_lossy(&text).lines() {
            for ((_, col), cell) in cols.iter_mut().zip(line.split(',')) {
                col.push(cell.parse().unwrap_or(f64::NAN));
            }
        }
        out.push((R::FILE.trim_end_matches(".csv"), cols));
        Ok(())
    }
    let mut out = Vec::new();
    columns::<VdfHRow>(dir, &mut out)?;
    columns::<VdfZRow>(dir, &mut out)?;
    columns::<CycleRow>(dir, &mut out)?;
    columns::<MsdRow>(dir, &mut out)?;
    columns::<SampleRow>(dir, &mut out)?;
    columns::<EnergyRow>(dir, &mut out)?;
    columns::<PhaseRow>(dir, &mut out)?;
    columns::<CorrBin>(dir, &mut out)?;
    columns::<WallBin>(dir, &mut out)?;
    columns::<SkBin>(dir, &mut out)?;
    columns::<SeriesRow>(dir, &mut out)?;
    Ok(out)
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
        // the fields in the columns' order ([`read_all_columns`] pairs them by position)
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&rows[0]).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let names: Vec<&str> = R::COLUMNS.iter().map(|c| c.0).collect();
        assert_eq!(text.lines().next().unwrap(), names.join(","), "{}", R::FILE);
    }

    /// Every table present comes back as columns with its infinities and NaN, none absent.
    #[test]
    fn a_folder_reads_back_as_columns() {
        let dir = std::env::temp_dir().join(format!("granvdf-columns-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let m = |tau: f64, msd: f64| MsdRow { tau, msd };
        write_table(&dir, &[m(0.25, f64::INFINITY), m(1.5, f64::NAN)]).unwrap();
        let all = read_all_columns(&dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(all.len(), 1);
        let (name, cols) = &all[0];
        assert_eq!(*name, "msd");
        assert_eq!(cols[0], ("tau", vec![0.25, 1.5]));
        assert_eq!(cols[1].0, "msd");
        assert!(cols[1].1[0] == f64::INFINITY && cols[1].1[1].is_nan());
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
    /// The structure's and the energy's tables read back what they wrote.
    #[test]
    fn structure_and_energy_tables_read_back_what_they_wrote() {
        round_trip(vec![CorrBin {
            r: x(1.0),
            pairs: 17,
            g: x(2.0),
            g_err: f64::NAN,
            vv: -x(3.0),
            vl: x(4.0),
            vt: x(5.0),
        }]);
        round_trip(vec![WallBin {
            distance: x(1.0),
            samples: 3,
            density_ratio: x(2.0),
            temperature_ratio: f64::NAN,
        }]);
        round_trip(vec![SkBin {
            k: x(1.0),
            s: x(2.0),
            modes: 4,
        }]);
        round_trip(vec![SeriesRow {
            block: 2,
            t_start: x(1.0),
            frames: 5,
            density_variance_ratio: x(2.0),
            mean_flow_over_thermal: x(3.0),
            cell_flow_rms_over_thermal: x(4.0),
            largest_cluster_fraction: x(5.0),
            velocity_correlation_length: f64::NAN,
            velocity_decay_length: x(8.0),
            density_decay_length: f64::NAN,
            velocity_at_5: -x(9.0),
            g_peak: x(6.0),
            s_k_min: x(7.0),
            density_map: Vec::new(),
            cells: 0,
        }]);
        round_trip(vec![EnergyRow {
            step: 1000,
            time: x(1.0),
            box_z: -x(2.0),
            translational: x(3.0),
            rotational: 1e-30,
            gravitational: x(4.0),
            elastic: 0.0,
            temperature_h: x(5.0),
        }]);
    }
}
