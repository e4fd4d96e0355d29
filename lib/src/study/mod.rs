//! The study of the letter: its Table 1 and Fig. 4 values ([`letter`]), sweeps of many runs
//! ([`sweep`], run by one pool that [`calibrate`] and [`reproduce`] share), the search for the
//! reading that fits Table 1 ([`calibrate`]) and the reproduction report ([`reproduce`]).
//!
//! ```
//! use granvdf::study::letter::TABLE1;
//! let steady = TABLE1.iter().filter(|r| r.preset.starts_with("paper/steady-")).count();
//! assert_eq!(steady, 13); // the twelve rows at N = 1000 and 3000, and the 10000-sphere row
//! ```

pub mod calibrate;
pub mod letter;
pub mod reproduce;
pub mod sweep;
