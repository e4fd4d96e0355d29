//! What the letter reports, in one place: its Table 1 (each row's preset, N and flatness K) and
//! its Fig. 4 fits of D(T) with the gamma it reads from them. `reproduce`, `calibrate`, `fit`
//! and the figures set granvdf's numbers beside these.
//!
//! ```
//! use granvdf::study::letter::{LETTER, TABLE1};
//! // the main row: 1000 spheres at 6.5 % area fraction, K = 8.00
//! let main = TABLE1.iter().find(|r| r.preset == "paper/steady-1000-6.5").unwrap();
//! assert_eq!((main.n, main.k_letter), (1000, 8.00));
//! // gamma = a sqrt(3m) from the sqrt fit's a
//! assert!((LETTER.sqrt_fit[0] * 3f64.sqrt() - LETTER.gamma).abs() < 1e-3);
//! ```

use serde::Serialize;

/// The letter's published numbers (Fig. 4 and the text), for comparison.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LetterValues {
    /// D = a sqrt(T) + b: [a, b].
    pub sqrt_fit: [f64; 2],
    /// D = a T^b + c: [a, b, c].
    pub power_fit: [f64; 3],
    /// gamma = 0.129 g.
    pub gamma: f64,
}

/// The letter's values.
pub const LETTER: LetterValues = LetterValues {
    sqrt_fit: [0.0744, -0.0054],
    power_fit: [0.0735, 0.452, -0.0078],
    gamma: 0.129,
};

/// One row of the letter's Table 1: label, preset, the letter's N and K, and which K to compare.
pub struct Row {
    pub label: &'static str,
    pub preset: &'static str,
    pub n: usize,
    pub k_letter: f64,
    /// Compare the flatness of the last 5 cycles (free cooling: the saturated value).
    pub last: bool,
}

/// The letter's Table 1, row by row.
pub const TABLE1: [Row; 19] = [
    Row {
        label: "steady 1000, 6.5 %",
        preset: "paper/steady-1000-6.5",
        n: 1000,
        k_letter: 8.00,
        last: false,
    },
    Row {
        label: "steady 1000, 10 %",
        preset: "paper/steady-1000-10",
        n: 1000,
        k_letter: 7.63,
        last: false,
    },
    Row {
        label: "steady 1000, 20 %",
        preset: "paper/steady-1000-20",
        n: 1000,
        k_letter: 6.90,
        last: false,
    },
    Row {
        label: "steady 1000, 30 %",
        preset: "paper/steady-1000-30",
        n: 1000,
        k_letter: 6.26,
        last: false,
    },
    Row {
        label: "steady 1000, 40 %",
        preset: "paper/steady-1000-40",
        n: 1000,
        k_letter: 5.67,
        last: false,
    },
    Row {
        label: "steady 1000, 50 %",
        preset: "paper/steady-1000-50",
        n: 1000,
        k_letter: 5.36,
        last: false,
    },
    Row {
        label: "steady 3000, 6.0 %",
        preset: "paper/steady-3000-6.0",
        n: 3000,
        k_letter: 9.57,
        last: false,
    },
    Row {
        label: "steady 3000, 10 %",
        preset: "paper/steady-3000-10",
        n: 3000,
        k_letter: 8.13,
        last: false,
    },
    Row {
        label: "steady 3000, 20 %",
        preset: "paper/steady-3000-20",
        n: 3000,
        k_letter: 7.03,
        last: false,
    },
    Row {
        label: "steady 3000, 30 %",
        preset: "paper/steady-3000-30",
        n: 3000,
        k_letter: 6.34,
        last: false,
    },
    Row {
        label: "steady 3000, 40 %",
        preset: "paper/steady-3000-40",
        n: 3000,
        k_letter: 5.64,
        last: false,
    },
    Row {
        label: "steady 3000, 50 %",
        preset: "paper/steady-3000-50",
        n: 3000,
        k_letter: 5.27,
        last: false,
    },
    Row {
        label: "steady 10000, 7.2 %",
        preset: "paper/steady-10000-7.2",
        n: 10000,
        k_letter: 6.85,
        last: false,
    },
    Row {
        label: "free cooling 10000, 7.2 %",
        preset: "paper/cooling-10000-7.2",
        n: 10000,
        k_letter: 4.20,
        last: true,
    },
    Row {
        label: "no tangential 1000, 6.5 %",
        preset: "paper/no-tangential-1000-6.5",
        n: 1000,
        k_letter: 3.26,
        last: false,
    },
    Row {
        label: "no tangential 3000, 6.0 %",
        preset: "paper/no-tangential-3000-6.0",
        n: 3000,
        k_letter: 3.43,
        last: false,
    },
    Row {
        label: "no slip 1000, 6.5 %",
        preset: "paper/no-slip-1000-6.5",
        n: 1000,
        k_letter: 3.27,
        last: false,
    },
    Row {
        label: "no slip 3000, 6.0 %",
        preset: "paper/no-slip-3000-6.0",
        n: 3000,
        k_letter: 3.43,
        last: false,
    },
    Row {
        label: "undulation 1300",
        preset: "paper/undulation-1300",
        n: 1300,
        k_letter: 4.10,
        last: false,
    },
];
