//! Streamed outputs of a run: [`Sink`], an append-only file whose length goes into checkpoints,
//! the per-frame series of the measurement ([`SeriesCsv`]) and the energy time series (CSV)
//! observer. (Snapshots in the LAMMPS dump format are written by
//! [`crate::interop::dump::LammpsDump`].)

use crate::output::run_folder::{EnergyRow, SampleRow, Table};
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::run::Observer;
use granvdf_dem::DemError;
use granvdf_dem::System;
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

/// An append-only text file that knows its length, so a checkpoint can record it and a resume
/// can cut off what was written after. Nothing reaches the disk before the first flush: a sink
/// created for a resumed run holds its header in memory until [`Sink::restore`] drops it, so a
/// resume that fails (a bad checkpoint, a file shorter than recorded) leaves every file as it was.
pub struct Sink {
    path: PathBuf,
    /// Bytes written but not yet on disk.
    buf: Vec<u8>,
    /// Open file (appending), or None until the first flush.
    file: Option<File>,
    /// On the first flush: cut the file to this length (0: a new file).
    cut_to: u64,
    /// Logical length: what is on disk plus `buf`.
    len: u64,
}

/// Buffer size (bytes) above which [`Sink::write`] writes through.
const SINK_BUFFER: usize = 1 << 16;

fn io(path: &Path) -> impl Fn(std::io::Error) -> DemError + '_ {
    move |source| DemError::Io {
        path: path.display().to_string(),
        source,
    }
}

impl Sink {
    /// A sink for `path`; the file is created (or cut to what a checkpoint recorded, after
    /// [`Sink::restore`]) only at the first flush.
    pub fn create(path: &Path) -> Result<Sink, DemError> {
        Ok(Sink {
            path: path.to_path_buf(),
            buf: Vec::new(),
            file: None,
            cut_to: 0,
            len: 0,
        })
    }
    pub fn write(&mut self, s: &str) -> Result<(), DemError> {
        self.buf.extend_from_slice(s.as_bytes());
        self.len += s.len() as u64;
        if self.buf.len() >= SINK_BUFFER {
            self.flush()?;
        }
        Ok(())
    }
    /// Flushes and records the length.
    pub fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        self.flush()?;
        // on disk before the checkpoint that records the length (survives a power cut too)
        self.file
            .as_ref()
            .expect("flush opens the file")
            .sync_data()
            .map_err(io(&self.path))?;
        w.u64(self.len);
        Ok(())
    }
    /// Takes the length recorded by [`Sink::save`]: checks the file holds at least that much and
    /// drops what this sink buffered since it was made; the file is cut at the first flush.
    pub fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        let len = r.u64()?;
        let have = std::fs::metadata(&self.path).map_err(io(&self.path))?.len();
        if have < len {
            return Err(DemError::Checkpoint(format!(
                "{} is shorter ({have} bytes) than at the checkpoint ({len} bytes): it was changed after the run stopped",
                self.path.display()
            )));
        }
        self.buf.clear();
        self.file = None;
        self.cut_to = len;
        self.len = len;
        Ok(())
    }
    /// Writes the buffer to the file (opening it, and cutting it to the checkpoint's length, the
    /// first time).
    pub fn flush(&mut self) -> Result<(), DemError> {
        if self.file.is_none() {
            let f = OpenOptions::new()
                .create(true)
                .write(true)
                .truncate(false)
                .open(&self.path)
                .map_err(io(&self.path))?;
            f.set_len(self.cut_to).map_err(io(&self.path))?;
            drop(f);
            self.file = Some(
                OpenOptions::new()
                    .append(true)
                    .open(&self.path)
                    .map_err(io(&self.path))?,
            );
        }
        let f = self.file.as_mut().expect("opened above");
        granvdf_dem::checkpoint::write_all_or_fault(f, &self.buf).map_err(io(&self.path))?;
        self.buf.clear();
        Ok(())
    }
}

/// series.csv: one line per frame of the run (all spheres), T, K, the speed flatness, the moving
/// fraction and m <v_z^2>.
pub struct SeriesCsv {
    sink: Sink,
}

impl SeriesCsv {
    /// The series of a run in `dir` (its header held until the first flush, as [`Sink`]'s).
    pub fn new(dir: &Path) -> Result<SeriesCsv, DemError> {
        let mut sink = Sink::create(&dir.join("series.csv"))?;
        sink.write(&SampleRow::head())?;
        Ok(SeriesCsv { sink })
    }

    /// Writes what is buffered to disk.
    pub fn flush(&mut self) -> Result<(), DemError> {
        self.sink.flush()
    }
}

impl super::FrameObserver for SeriesCsv {
    fn frame(&mut self, f: &super::Frame) -> Result<(), DemError> {
        let s = f.sums;
        let row = SampleRow {
            time: f.t,
            temperature: s.temperature(),
            flatness: s.flatness(),
            speed_flatness: s.speed_flatness(),
            moving_fraction: s.moving_fraction(),
            temperature_z: s.temperature_z(),
        };
        self.sink.write(&row.line())
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        self.sink.save(w)
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.sink.restore(r)
    }
}

/// Energy budget every `interval` steps: step, time, box position, energies, horizontal temperature.
pub struct EnergyCsv {
    sink: Sink,
    interval: u64,
}

impl EnergyCsv {
    pub fn new(path: &Path, interval: u64) -> Result<Self, DemError> {
        let mut sink = Sink::create(path)?;
        sink.write(&EnergyRow::head())?;
        Ok(EnergyCsv {
            sink,
            interval: interval.max(1),
        })
    }
}

impl Observer for EnergyCsv {
    fn name(&self) -> &'static str {
        "energy"
    }
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, sys: &System) -> Result<(), DemError> {
        let e = sys.energies();
        let (zc, _) = sys.container_at_now();
        let row = EnergyRow {
            step: sys.steps(),
            time: sys.time(),
            box_z: zc,
            translational: e.translational,
            rotational: e.rotational,
            gravitational: e.gravitational,
            elastic: e.elastic,
            temperature_h: e.temperature_h,
        };
        self.sink.write(&row.line())
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        self.sink.save(w)
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.sink.restore(r)
    }
    fn finish(&mut self, _sys: &System) -> Result<(), DemError> {
        self.sink.flush()
    }
}
