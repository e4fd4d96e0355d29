//! `granvdf reproduce --smoke` runs the whole pipeline (every Table 1 row, the Fig. 4 sweep, the
//! Langevin ensemble, the Fokker-Planck solve, the fits) and writes valid PNGs and a report.

use std::process::Command;

/// Width and height from a PNG's IHDR chunk, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    (
        u32::from_be_bytes(bytes[16..20].try_into().unwrap()),
        u32::from_be_bytes(bytes[20..24].try_into().unwrap()),
    )
}

#[test]
fn the_smoke_reproduction_writes_every_figure_and_a_report_with_table_1() {
    let d = std::env::temp_dir().join(format!("granvdf-reproduce-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let out = Command::new(env!("CARGO_BIN_EXE_granvdf"))
        .args(["reproduce", "--smoke", "--out", d.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    for row in [
        "steady 1000, 6.5 %",
        "steady 3000, 50 %",
        "free cooling 10000",
        "no tangential 3000",
        "no slip 1000",
        "undulation 1300",
        "D = a sqrt(T) + b",
        "gamma = a sqrt(3) g",
    ] {
        assert!(report.contains(row), "report lacks `{row}`");
    }
    for (f, size) in [
        ("fig2_vdf_steady.png", (900, 650)),
        ("fig3_vdf_other.png", (900, 650)),
        ("fig4_diffusion.png", (1500, 640)),
        ("flatness_per_cycle.png", (900, 520)),
        ("langevin_vs_exact.png", (900, 650)),
        ("fp_vs_exact.png", (900, 650)),
    ] {
        let b = std::fs::read(d.join("figures").join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(png_size(&b), size, "{f}");
        assert!(b.len() > 10_000, "{f} is nearly empty");
    }
}
