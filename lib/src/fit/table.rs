//! Reading a D(T) table: CSV with a header naming at least the columns T and D, with T_err, D_err
//! and group where known (any order, case-insensitive; other names through [`ColumnNames`]);
//! blank lines and lines starting with '#' skipped.

use super::Point;
use std::path::Path;

/// Errors while reading a table; each names the line and the fix.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TableError {
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
    #[error("the table has no header line; the first line must name the columns, e.g. T,T_err,D,D_err,group")]
    NoHeader,
    #[error("the header has no column {0:?}; it needs T and D (T_err, D_err and group optional; other names with --t-col, --d-col, ...)")]
    MissingColumn(String),
    #[error("line {line}: {found} fields, the header has {expected}; fix the row")]
    FieldCount {
        line: usize,
        found: usize,
        expected: usize,
    },
    #[error("line {line}, column {column}: {text:?} is not a number")]
    NotANumber {
        line: usize,
        column: &'static str,
        text: String,
    },
}

/// The names of a table's columns (matched case-insensitively); None: the default name or the
/// sweep table's summary key.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ColumnNames {
    pub t: Option<String>,
    pub t_err: Option<String>,
    pub d: Option<String>,
    pub d_err: Option<String>,
    pub group: Option<String>,
}

/// A row the fit left out, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Dropped {
    /// Line in the file (1 = the header).
    pub line: usize,
    /// The row's first field (a sweep table's point name) and the reason.
    pub row: String,
    pub reason: String,
}

/// A parsed table: its points, the rows left out, and whether it had error columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    pub points: Vec<Point>,
    /// Rows left out (a sweep table's rows whose `steady` is false, a groups table's groups with
    /// a seed that was not steady), with the reason.
    pub dropped: Vec<Dropped>,
    /// False: no D error column, every D_err set to 1 (fit unweighted, errors from the scatter).
    pub has_d_err: bool,
    pub has_t_err: bool,
}

/// Column positions of the required fields and the optional group.
struct Columns {
    t: usize,
    t_err: Option<usize>,
    d: usize,
    d_err: Option<usize>,
    group: Option<usize>,
    /// A `steady` column (sweep tables): rows with `false` are left out.
    steady: Option<usize>,
    /// A `steady_reason` column, quoted when a row is left out.
    steady_reason: Option<usize>,
    /// A groups table's `count` and `steady_count` (`granvdf sweep merge`'s groups.csv): a group
    /// enters only when every one of its seeds is steady.
    seeds: Option<(usize, usize)>,
    count: usize,
}

fn columns(names: &[String], spec: &ColumnNames) -> Result<Columns, TableError> {
    // each field under its given name, else its short name or the summary key a sweep table
    // (`granvdf sweep merge`) uses
    let find = |given: &Option<String>, n: &str, alias: &str| -> Result<usize, TableError> {
        match given {
            Some(g) => {
                let g = g.to_ascii_lowercase();
                names
                    .iter()
                    .position(|h| *h == g)
                    .ok_or(TableError::MissingColumn(g))
            }
            None => names
                .iter()
                .position(|h| h == &n.to_ascii_lowercase() || h == alias)
                .ok_or(TableError::MissingColumn(n.to_string())),
        }
    };
    // a named optional column must exist; an unnamed one may be absent
    let optional = |given: &Option<String>, n: &str, alias: &str| match given {
        Some(_) => find(given, n, alias).map(Some),
        None => Ok(find(given, n, alias).ok()),
    };
    Ok(Columns {
        t: find(&spec.t, "T", "temperature")?,
        t_err: optional(&spec.t_err, "T_err", "temperature_err")?,
        d: find(&spec.d, "D", "diffusion")?,
        d_err: optional(&spec.d_err, "D_err", "diffusion_err")?,
        group: optional(&spec.group, "group", "particles")?,
        steady: names.iter().position(|h| h == "steady"),
        steady_reason: names.iter().position(|h| h == "steady_reason"),
        seeds: names
            .iter()
            .position(|h| h == "count")
            .zip(names.iter().position(|h| h == "steady_count")),
        count: names.len(),
    })
}

/// Parses CSV text into points (values are not range-checked here: the fits do that). Read with
/// the csv crate: quoted fields may hold commas.
///
/// ```ignore
/// let p = parse_table("T,T_err,D,D_err\n1.0,0.01,0.07,0.002\n").unwrap();
/// assert_eq!(p[0].d, 0.07);
/// ```
pub fn parse_table(text: &str) -> Result<Vec<Point>, TableError> {
    Ok(parse_table_with(text, &ColumnNames::default())?.points)
}

/// Parses CSV text with the columns named by `spec`; a missing T_err is 0, a missing D_err 1
/// (said in [`Table::has_d_err`]).
pub fn parse_table_with(text: &str, spec: &ColumnNames) -> Result<Table, TableError> {
    let mut r = crate::output::csv::reader(text);
    let header = r
        .headers()
        .map_err(|e| TableError::Io {
            path: "table".into(),
            message: e.to_string(),
        })?
        .clone();
    if header.iter().all(str::is_empty) {
        return Err(TableError::NoHeader);
    }
    let names: Vec<String> = header.iter().map(str::to_ascii_lowercase).collect();
    let c = columns(&names, spec)?;
    let (mut out, mut dropped) = (Vec::new(), Vec::new());
    for rec in r.records() {
        let rec = rec.map_err(|e| TableError::Io {
            path: "table".into(),
            message: e.to_string(),
        })?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        if rec.len() != c.count {
            return Err(TableError::FieldCount {
                line,
                found: rec.len(),
                expected: c.count,
            });
        }
        let f = |k: usize| rec.get(k).unwrap_or("");
        if c.steady.is_some_and(|k| f(k) == "false") {
            let why = c.steady_reason.map(f).filter(|r| !r.is_empty());
            dropped.push(Dropped {
                line,
                row: f(0).to_string(),
                reason: match why {
                    Some(r) => format!("not steady: {r}"),
                    None => "not steady (steady = false)".into(),
                },
            });
            continue;
        }
        if let Some((n, s)) = c.seeds.filter(|&(n, s)| f(n) != f(s)) {
            dropped.push(Dropped {
                line,
                row: f(0).to_string(),
                reason: format!("not steady: {} of its {} seeds steady", f(s), f(n)),
            });
            continue;
        }
        let num = |k: usize, column: &'static str| {
            f(k).parse::<f64>().map_err(|_| TableError::NotANumber {
                line,
                column,
                text: f(k).into(),
            })
        };
        let or = |k: Option<usize>, column: &'static str, default: f64| {
            k.map_or(Ok(default), |k| num(k, column))
        };
        out.push(Point {
            t: num(c.t, "T")?,
            t_err: or(c.t_err, "T_err", 0.0)?,
            d: num(c.d, "D")?,
            d_err: or(c.d_err, "D_err", 1.0)?,
            group: c
                .group
                .map(|g| {
                    if names[g] == "particles" {
                        format!("N={}", f(g))
                    } else {
                        f(g).to_string()
                    }
                })
                .unwrap_or_default(),
        });
    }
    Ok(Table {
        points: out,
        dropped,
        has_d_err: c.d_err.is_some(),
        has_t_err: c.t_err.is_some(),
    })
}

/// Reads and parses a CSV table file with the default column names.
pub fn read_table(path: &Path) -> Result<Vec<Point>, TableError> {
    Ok(read_table_with(path, &ColumnNames::default())?.points)
}

/// Reads and parses a CSV table file with the columns named by `spec`.
pub fn read_table_with(path: &Path, spec: &ColumnNames) -> Result<Table, TableError> {
    let text = std::fs::read_to_string(path).map_err(|e| TableError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_table_with(&text, spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_with_reordered_columns_comments_and_groups_is_read() {
        let p = parse_table("# D(T)\ngroup, D, D_err, t, T_ERR\n\nN=1000, 0.07, 0.002, 1.0, 0.01\nN=3000,0.1,0.003,2,0.02\n").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(
            p[1],
            Point {
                t: 2.0,
                t_err: 0.02,
                d: 0.1,
                d_err: 0.003,
                group: "N=3000".into()
            }
        );
    }

    #[test]
    fn bad_tables_name_the_line_and_the_fix() {
        assert_eq!(parse_table("").unwrap_err(), TableError::NoHeader);
        assert_eq!(
            parse_table("T,T_err,D_err\n").unwrap_err(),
            TableError::MissingColumn("D".into())
        );
        // the errors are optional, but a column named by the caller must be there
        let t = parse_table_with("T,D\n1,0.07\n", &ColumnNames::default()).unwrap();
        assert!(!t.has_d_err && !t.has_t_err);
        assert_eq!((t.points[0].t_err, t.points[0].d_err), (0.0, 1.0));
        let named = ColumnNames {
            d_err: Some("sigma".into()),
            ..Default::default()
        };
        assert_eq!(
            parse_table_with("T,D\n1,0.07\n", &named).unwrap_err(),
            TableError::MissingColumn("sigma".into())
        );
        let e = parse_table("T,T_err,D,D_err\n1,0,0.1\n").unwrap_err();
        assert_eq!(
            e,
            TableError::FieldCount {
                line: 2,
                found: 3,
                expected: 4
            }
        );
        let e = parse_table("T,T_err,D,D_err\n1,0,x,0.1\n").unwrap_err();
        assert!(e.to_string().contains("line 2, column D"), "{e}");
    }

    #[test]
    fn a_run_or_a_seed_group_that_was_not_steady_never_enters() {
        let t = parse_table_with(
            "run,T,D,D_err,steady,steady_reason\na,1,0.07,0.01,true,\nb,2,0.1,0.01,false,T drifts\n",
            &ColumnNames::default(),
        )
        .unwrap();
        assert_eq!(t.points.len(), 1);
        assert_eq!(t.dropped[0].reason, "not steady: T drifts");
        // a groups.csv: the group with one seed of three not steady is left out, whatever its mean
        let t = parse_table_with(
            "group,count,steady_count,T,D,D_err\na,3,3,1,0.07,0.01\nb,3,2,2,0.1,0.01\nc,1,1,3,0.2,0.01\n",
            &ColumnNames::default(),
        )
        .unwrap();
        assert_eq!(t.points.iter().map(|p| p.t).collect::<Vec<_>>(), [1.0, 3.0]);
        assert_eq!(t.dropped.len(), 1);
        assert_eq!(t.dropped[0].row, "b");
        assert_eq!(t.dropped[0].reason, "not steady: 2 of its 3 seeds steady");
    }

    #[test]
    fn a_quoted_group_with_a_comma_is_one_field() {
        let p =
            parse_table("T,T_err,D,D_err,group\n1,0.1,0.07,0.002,\"N=1000, mu=0.8\"\n").unwrap();
        assert_eq!(p[0].group, "N=1000, mu=0.8");
    }
}
