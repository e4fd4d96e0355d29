//! Other engines and file formats: the LAMMPS export (data file and deck), the LAMMPS dump format
//! (one module writes and reads it), and CSV tables.

pub mod csv;
pub mod dump;
pub mod export;
