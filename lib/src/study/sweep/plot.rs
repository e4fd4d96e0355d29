//! `granvdf sweep plot`: one summary column of merged sweeps (`DIR/table.json`, one or more
//! folders) against one option, a series per value of a grouping key (and per sweep), error bars
//! from the matching `_err` column, as a PNG; so a sweep is read without a page of numpy.

use crate::plot::figures::{fig_sweep, ErrSeries, SweepFigure};
use crate::Result;
use serde_json::Value;
use std::path::PathBuf;

/// What `granvdf sweep plot` draws (its flags, field for field).
#[derive(Clone, Debug, Default)]
pub struct SweepPlot {
    /// The sweep's output folder (holding table.json from `granvdf sweep merge`); several
    /// folders draw their series side by side, each label led by its sweep's name.
    pub dirs: Vec<PathBuf>,
    /// The option on the x axis: a key set by the sweep (e.g. contact.bottom.mu) or a summary
    /// column.
    pub x: String,
    /// The summary column on the y axis (its `_err` column, if any, gives the error bars).
    pub y: String,
    /// One series per value of this key (a sweep key, `base`, or a summary column).
    pub group: String,
    /// Keep only the runs where KEY has VALUE (repeatable), e.g. --where contact.bottom.mu=0.8;
    /// a VALUE ending in `*` keeps the values that start with the rest, e.g. --where run=steady-*.
    pub filters: Vec<String>,
    /// Leave out the runs whose summary says they are not steady.
    pub steady_only: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Dashed horizontal reference lines, LABEL=VALUE (repeatable), e.g. --hline "letter 6.5 %=8.00".
    pub hlines: Vec<String>,
    /// Figure title (default: "Y against X").
    pub title: Option<String>,
    /// Label of the x axis (default: the --x key).
    pub x_label: Option<String>,
    /// Label of the y axis (default: the --y column).
    pub y_label: Option<String>,
    /// A reference curve LABEL=X:Y,X:Y,... drawn beside the sweep's series (repeatable), e.g.
    /// --series "letter=0.065:8.00,0.2:6.90,0.4:5.67".
    pub references: Vec<String>,
    /// Plot the seed groups (DIR/groups.json: means over seeds, error bars from their spread)
    /// instead of every run.
    pub seed_means: bool,
    /// Output PNG (default DIR/plot-Y-X.png, in the first folder).
    pub out: Option<PathBuf>,
    /// Legend labels renamed, FROM=>TO (repeatable; FROM a whole label as drawn without it), e.g.
    /// --rename "literal-table: particles=1000=>literal, N = 1000".
    pub renames: Vec<String>,
    /// A lower panel of the series whose label contains PATTERN over the reference curve named
    /// REFERENCE at the same x, PATTERN=REFERENCE split at the first `=` (repeatable), e.g.
    /// --ratio "1000=letter, N = 1000".
    pub ratios: Vec<String>,
}

/// The value of `key` in one row of table.json: a summary column, a key the sweep set, or a
/// field of the point (`base`, `name`).
fn lookup<'a>(row: &'a Value, key: &str) -> Option<&'a Value> {
    let found = |v: &'a Value| if v.is_null() { None } else { Some(v) };
    found(&row[key])
        .or_else(|| found(&row["point"]["set"][key]))
        .or_else(|| found(&row["point"][key]))
}

fn text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        o => o.to_string(),
    }
}

/// Whether `v` equals the command-line `want` (numerically when both are numbers); a `want`
/// ending in `*` matches the values that start with the rest (`run=steady-*`).
fn matches(v: &Value, want: &str) -> bool {
    if let Some(prefix) = want.strip_suffix('*') {
        return text(v).starts_with(prefix);
    }
    match (v.as_f64(), want.parse::<f64>()) {
        (Some(a), Ok(b)) => a == b,
        _ => text(v) == want,
    }
}

/// LABEL=VALUE split at the last '=' (labels may hold one, numbers never do).
fn split_pair<'a>(s: &'a str, what: &str) -> Result<(&'a str, &'a str)> {
    s.rsplit_once('=')
        .ok_or_else(|| format!("{what} `{s}`: expected KEY=VALUE").into())
}

/// The rows of one sweep folder's table.json (or groups.json with `seed_means`).
fn read_rows(dir: &std::path::Path, seed_means: bool) -> Result<Vec<Value>> {
    let table = dir.join(if seed_means {
        "groups.json"
    } else {
        "table.json"
    });
    let bytes = std::fs::read(&table).map_err(|e| {
        format!(
            "{}: {e} (run `granvdf sweep merge {}` first)",
            table.display(),
            dir.display()
        )
    })?;
    Ok(serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", table.display()))?)
}

/// The sweep's name as the folder gives it (`out/sweep-NAME` gives NAME).
fn sweep_label(dir: &std::path::Path) -> String {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    name.strip_prefix("sweep-")
        .map(str::to_string)
        .unwrap_or(name)
}

/// Draws the plot and returns the PNG written.
pub fn plot(a: &SweepPlot) -> Result<PathBuf> {
    // Keys never hold '=', values may (run names): split --where at the first one.
    let filters: Vec<(&str, &str)> = a
        .filters
        .iter()
        .map(|f| {
            f.split_once('=')
                .ok_or_else(|| format!("--where `{f}`: expected KEY=VALUE").into())
        })
        .collect::<Result<_>>()?;
    let hlines: Vec<(String, f64)> = a
        .hlines
        .iter()
        .map(|h| {
            let (l, v) = split_pair(h, "--hline")?;
            let v: f64 = v
                .parse()
                .map_err(|_| format!("--hline `{h}`: `{v}` is not a number"))?;
            Ok((l.to_string(), v))
        })
        .collect::<Result<_>>()?;
    let tables: Vec<Vec<Value>> = a
        .dirs
        .iter()
        .map(|d| read_rows(d, a.seed_means))
        .collect::<Result<_>>()?;
    let mut series = Vec::new();
    for (dir, rows) in a.dirs.iter().zip(&tables) {
        let mut own = collect(rows, &a.x, &a.y, &a.group, &filters, a.steady_only)
            .map_err(|e| format!("{}: {e}", dir.display()))?;
        if a.dirs.len() > 1 {
            let sweep = sweep_label(dir);
            for s in &mut own {
                s.0 = format!("{sweep}: {}={}", a.group, s.0);
            }
        }
        series.extend(own);
    }
    let mut references: Vec<ErrSeries> = a
        .references
        .iter()
        .map(|r| reference(r))
        .collect::<Result<_>>()?;
    rename(&a.renames, &mut series, &mut references)?;
    let ratio = ratios(&a.ratios, &series, &references)?;
    let name = |s: &str| s.replace(['/', '.', ' '], "_");
    let out = a.out.clone().unwrap_or_else(|| {
        a.dirs[0].join(format!(
            "plot-{}-{}{}.png",
            name(&a.y),
            name(&a.x),
            if a.seed_means { "-seed-means" } else { "" }
        ))
    });
    let title = a
        .title
        .clone()
        .unwrap_or_else(|| format!("{} against {}", a.y, a.x));
    let (xl, yl) = (
        a.x_label.as_deref().unwrap_or(&a.x),
        a.y_label.as_deref().unwrap_or(&a.y),
    );
    let ratio_label = format!("{yl} / reference");
    let fig = SweepFigure {
        labels: [&title, xl, yl],
        series: &series,
        references: &references,
        hlines: &hlines,
        log_y: a.log_y,
        ratio: &ratio,
        ratio_label: &ratio_label,
    };
    let size = if ratio.iter().all(Vec::is_empty) {
        (900, 600)
    } else {
        (900, 800)
    };
    fig_sweep(&out, &fig, size)?;
    Ok(out)
}

/// A reference curve from LABEL=X:Y,X:Y,... (no error bars).
fn reference(s: &str) -> Result<ErrSeries> {
    let (label, pts) = split_pair(s, "--series")?;
    let pts = pts
        .split(',')
        .map(|p| {
            let (x, y) = p
                .split_once(':')
                .ok_or_else(|| format!("--series `{s}`: `{p}` is not X:Y"))?;
            let num = |v: &str| {
                v.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("--series `{s}`: `{v}` is not a number"))
            };
            Ok((num(x)?, num(y)?, 0.0))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((label.to_string(), pts))
}

/// Applies the FROM=>TO renames to the series and reference labels; a FROM that names no label
/// is refused with the labels there are.
fn rename(renames: &[String], series: &mut [ErrSeries], refs: &mut [ErrSeries]) -> Result<()> {
    for r in renames {
        // labels hold '=' (particles=1000, N = 1000): the separator is "=>"
        let (from, to) = r
            .split_once("=>")
            .ok_or_else(|| format!("--rename `{r}`: expected FROM=>TO"))?;
        let mut hit = false;
        for s in series.iter_mut().chain(refs.iter_mut()) {
            if s.0 == from {
                s.0 = to.to_string();
                hit = true;
            }
        }
        if !hit {
            let all: Vec<&str> = series
                .iter()
                .chain(refs.iter())
                .map(|s| s.0.as_str())
                .collect();
            return Err(format!(
                "--rename `{r}`: no series is labelled `{from}`; the labels are: {}",
                all.join("; ")
            )
            .into());
        }
    }
    Ok(())
}

/// For each series, its points over the reference its --ratio names (PATTERN=REFERENCE: the
/// series whose label contains PATTERN), at the x values the reference has (within 1e-9
/// relative); empty for a series no --ratio matches.
fn ratios(
    specs: &[String],
    series: &[ErrSeries],
    refs: &[ErrSeries],
) -> Result<Vec<Vec<(f64, f64, f64)>>> {
    let mut out = vec![Vec::new(); series.len()];
    for spec in specs {
        // references are labelled with '=' in them (N = 1000): split at the first one
        let (pat, rname) = spec
            .split_once('=')
            .ok_or_else(|| format!("--ratio `{spec}`: expected PATTERN=REFERENCE"))?;
        let Some(rf) = refs.iter().find(|r| r.0 == rname) else {
            let names: Vec<&str> = refs.iter().map(|r| r.0.as_str()).collect();
            return Err(format!("--ratio `{spec}`: no reference curve (--series) is labelled `{rname}`; they are: {}", names.join("; ")).into());
        };
        let mut hit = false;
        for (s, o) in series.iter().zip(out.iter_mut()) {
            if !s.0.contains(pat) {
                continue;
            }
            hit = true;
            *o =
                s.1.iter()
                    .filter_map(|&(x, y, e)| {
                        let at =
                            rf.1.iter()
                                .find(|p| (p.0 - x).abs() <= 1e-9 * x.abs().max(1.0))?;
                        (at.1 != 0.0).then(|| (x, y / at.1, e / at.1.abs()))
                    })
                    .collect();
        }
        if !hit {
            let names: Vec<&str> = series.iter().map(|r| r.0.as_str()).collect();
            return Err(format!(
                "--ratio `{spec}`: no series label contains `{pat}`; they are: {}",
                names.join("; ")
            )
            .into());
        }
    }
    Ok(out)
}

/// Orders labels with their numbers compared as numbers ("psi=6.5" before "psi=20"; labels
/// that are whole numbers, negative ones too, by value).
fn natural(a: &str, b: &str) -> std::cmp::Ordering {
    if let (Ok(p), Ok(q)) = (a.parse::<f64>(), b.parse::<f64>()) {
        return p.total_cmp(&q);
    }
    fn chunks(s: &str) -> Vec<(bool, String)> {
        let mut out: Vec<(bool, String)> = Vec::new();
        for c in s.chars() {
            let num = c.is_ascii_digit() || (c == '.' && out.last().is_some_and(|l| l.0));
            match out.last_mut() {
                Some(l) if l.0 == num => l.1.push(c),
                _ => out.push((num, c.to_string())),
            }
        }
        out
    }
    let (ca, cb) = (chunks(a), chunks(b));
    for (x, y) in ca.iter().zip(&cb) {
        let o = match (x.0, y.0, x.1.parse::<f64>(), y.1.parse::<f64>()) {
            (true, true, Ok(p), Ok(q)) => p.total_cmp(&q),
            _ => x.1.cmp(&y.1),
        };
        if o != std::cmp::Ordering::Equal {
            return o;
        }
    }
    ca.len().cmp(&cb.len())
}

/// The series of the plot, groups in natural order of their labels, points sorted by x.
fn collect(
    rows: &[Value],
    x: &str,
    y: &str,
    group: &str,
    filters: &[(&str, &str)],
    steady_only: bool,
) -> Result<Vec<ErrSeries>> {
    let mut series: Vec<ErrSeries> = Vec::new();
    let (mut seen_x, mut seen_y) = (false, false);
    for row in rows {
        if !filters
            .iter()
            .all(|(k, v)| lookup(row, k).is_some_and(|got| matches(got, v)))
        {
            continue;
        }
        if steady_only && row["steady"] == Value::Bool(false) {
            continue;
        }
        let xv = lookup(row, x).and_then(Value::as_f64);
        let yv = lookup(row, y).and_then(Value::as_f64);
        seen_x |= xv.is_some();
        seen_y |= yv.is_some();
        let (Some(xv), Some(yv)) = (xv, yv) else {
            continue;
        };
        let err = lookup(row, &format!("{y}_err"))
            .and_then(Value::as_f64)
            .unwrap_or(0.0);
        let label = lookup(row, group)
            .map(text)
            .unwrap_or_else(|| "(none)".into());
        match series.iter_mut().find(|s| s.0 == label) {
            Some(s) => s.1.push((xv, yv, err)),
            None => series.push((label, vec![(xv, yv, err)])),
        }
    }
    let keys = || {
        rows.first()
            .map(|r| {
                let mut k: Vec<String> = r
                    .as_object()
                    .map(|o| o.keys().filter(|k| *k != "point").cloned().collect())
                    .unwrap_or_default();
                k.extend(
                    r["point"]["set"]
                        .as_object()
                        .map(|o| o.keys().cloned().collect::<Vec<_>>())
                        .unwrap_or_default(),
                );
                k.join(", ")
            })
            .unwrap_or_default()
    };
    if !seen_x {
        return Err(format!("--x {x}: no run has a number there; keys: {}", keys()).into());
    }
    if !seen_y {
        return Err(format!("--y {y}: no run has a number there; keys: {}", keys()).into());
    }
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    series.sort_by(|a, b| natural(&a.0, &b.0));
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn rows() -> Vec<Value> {
        let row = |base: &str, mu: f64, k: f64, steady: bool| {
            json!({"flatness": k, "flatness_err": 0.1, "steady": steady,
                   "point": {"base": base, "name": "n", "set": {"contact.bottom.mu": mu}}})
        };
        vec![
            row("b", 0.1, 7.0, false),
            row("a", 0.2, 5.0, true),
            row("a", 0.1, 4.0, true),
            row("b", 0.2, 9.0, true),
        ]
    }

    #[test]
    fn labels_sort_with_their_numbers_as_numbers() {
        let mut v = vec![
            "p/s-1000-6.5",
            "p/s-1000-40",
            "p/s-1000-20",
            "p/s-300-20",
            "a",
        ];
        v.sort_by(|a, b| natural(a, b));
        assert_eq!(
            v,
            [
                "a",
                "p/s-300-20",
                "p/s-1000-6.5",
                "p/s-1000-20",
                "p/s-1000-40"
            ]
        );
        let mut w = vec!["0.15", "-0.05", "0", "-0.15"];
        w.sort_by(|a, b| natural(a, b));
        assert_eq!(w, ["-0.15", "-0.05", "0", "0.15"]);
    }

    /// Series by group in natural order, points sorted by x, errors from the `_err` column;
    /// filters and the steady-only switch drop runs.
    #[test]
    fn a_merged_table_becomes_one_series_per_group() {
        let s = collect(&rows(), "contact.bottom.mu", "flatness", "base", &[], false).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(
            s[0],
            ("a".to_string(), vec![(0.1, 4.0, 0.1), (0.2, 5.0, 0.1)])
        );
        let s = collect(
            &rows(),
            "contact.bottom.mu",
            "flatness",
            "base",
            &[("base", "b")],
            true,
        )
        .unwrap();
        assert_eq!(s, vec![("b".to_string(), vec![(0.2, 9.0, 0.1)])]);
        let s = collect(
            &rows(),
            "contact.bottom.mu",
            "flatness",
            "base",
            &[("contact.bottom.mu", "0.10")],
            false,
        )
        .unwrap();
        assert_eq!(s.iter().map(|x| x.1.len()).sum::<usize>(), 2);
        // a trailing * keeps the values with that start, and only those
        let rows = [
            json!({"flatness": 1.0, "point": {"name": "steady-1000-20", "set": {"x": 1.0}}}),
            json!({"flatness": 2.0, "point": {"name": "no-slip-1000-6.5", "set": {"x": 2.0}}}),
        ];
        let s = collect(
            &rows,
            "x",
            "flatness",
            "name",
            &[("name", "steady-*")],
            false,
        )
        .unwrap();
        assert_eq!(
            s,
            vec![("steady-1000-20".to_string(), vec![(1.0, 1.0, 0.0)])]
        );
    }

    /// A key that no run has is named in the error with the keys that exist.
    #[test]
    fn an_unknown_key_is_refused_with_the_keys_there_are() {
        let e = collect(
            &rows(),
            "contact.bottom.muu",
            "flatness",
            "base",
            &[],
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("--x contact.bottom.muu")
                && e.contains("keys: ")
                && e.contains("contact.bottom.mu"),
            "{e}"
        );
        let e = collect(&rows(), "contact.bottom.mu", "flatnes", "base", &[], false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--y flatnes") && e.contains("flatness_err"),
            "{e}"
        );
    }

    /// Renames take whole labels with '=' in them; ratios divide by the reference at the same x
    /// (the dilute rows' x differ between N, so each N names its own letter curve), scale the
    /// error alike, skip x values the reference lacks, and name what they could not find.
    #[test]
    fn renames_and_ratios_follow_the_labels_and_the_x_values() {
        let mut series = vec![
            (
                "lit: particles=1000".to_string(),
                vec![(0.065, 16.0, 2.0), (0.2, 6.9, 0.1), (0.3, 1.0, 0.1)],
            ),
            ("lit: particles=3000".to_string(), vec![(0.06, 9.57, 0.0)]),
        ];
        let mut refs = vec![
            (
                "letter, N = 1000".to_string(),
                vec![(0.065, 8.0, 0.0), (0.2, 6.9, 0.0)],
            ),
            ("letter, N = 3000".to_string(), vec![(0.06, 9.57, 0.0)]),
        ];
        rename(
            &["lit: particles=1000=>literal, N = 1000".into()],
            &mut series,
            &mut refs,
        )
        .unwrap();
        assert_eq!(series[0].0, "literal, N = 1000");
        let e = rename(&["nothing=>x".into()], &mut series, &mut refs)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no series is labelled `nothing`") && e.contains("literal, N = 1000"),
            "{e}"
        );
        let specs = [
            "1000=letter, N = 1000".to_string(),
            "3000=letter, N = 3000".to_string(),
        ];
        let r = ratios(&specs, &series, &refs).unwrap();
        assert_eq!(r[0], vec![(0.065, 2.0, 0.25), (0.2, 1.0, 0.1 / 6.9)]);
        assert_eq!(r[1], vec![(0.06, 1.0, 0.0)]);
        let e = ratios(&["1000=letter".into()], &series, &refs)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("no reference curve") && e.contains("letter, N = 3000"),
            "{e}"
        );
        let e = ratios(&["5000=letter, N = 1000".into()], &series, &refs)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no series label contains `5000`"), "{e}");
    }
}
