//! What every figure shares: the embedded DejaVu Sans font (so no system font is needed), the
//! colour cycle and the tick-label format. The figures themselves are in [`figures`].
//!
//! ```
//! use granvdf::plot::figures::fig_timeseries;
//! # fn main() -> granvdf::Result {
//! let path = std::env::temp_dir().join(format!("granvdf-doc-plot-{}.png", std::process::id()));
//! let series = [("run".to_string(), vec![(0.0, 1.0, 0.1), (1.0, 1.2, 0.1), (2.0, 1.1, 0.1)])];
//! fig_timeseries(&path, "T per cycle", "cycle", "T", &series, &[], false, (600, 400))?;
//! assert!(std::fs::metadata(&path)?.len() > 1000);
//! # std::fs::remove_file(&path)?;
//! # Ok(())
//! # }
//! ```

pub mod figures;
pub mod runs;

use plotters::prelude::*;
use std::sync::Once;

/// The embedded font, registered once as "sans-serif".
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Registers the embedded font with plotters (idempotent).
pub fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is embedded at build time; failure would be a build defect.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// The colour cycle of every chart (matplotlib's first six).
pub const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// A compact tick label: 3 significant digits, scientific outside [1e-3, 1e4).
pub fn short(v: f64) -> String {
    short_in(v, false)
}

/// A tick label of an axis: [`short`], except that on a logarithmic axis reaching beyond
/// [1e-3, 1e4) every power of ten is written 1eK, so that one axis never mixes 0.001 and 1e-4.
///
/// ```
/// use granvdf::plot::tick;
/// assert_eq!((tick(0.001, (1e-5, 2.0), true), tick(1e-4, (1e-5, 2.0), true)), ("1e-3".into(), "1e-4".into()));
/// assert_eq!((tick(0.01, (0.005, 2.0), true), tick(2.0, (1e-5, 2.0), true)), ("0.01".into(), "2".into()));
/// ```
pub fn tick(v: f64, range: (f64, f64), log: bool) -> String {
    let wide = log && (range.0.min(range.1) < 1e-3 || range.0.max(range.1) >= 1e4);
    short_in(v, wide)
}

/// [`short`], with every power of ten written 1eK when `decades`.
fn short_in(v: f64, decades: bool) -> String {
    if decades && v > 0.0 {
        let k = v.log10().round();
        if (v / 10f64.powf(k) - 1.0).abs() < 1e-9 {
            return format!("1e{}", k as i64);
        }
    }
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.1e}").replace(".0e", "e")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}
