//! Reading a D(T) table: CSV with a header naming at least the columns T, T_err, D, D_err (any
//! order, case-insensitive), optionally group; blank lines and lines starting with '#' skipped.

use super::Point;
use std::path::Path;

/// Errors while reading a table; each names the line and the fix.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TableError {
    #[error("cannot read {path}: {message}")]
    Io { path: String, message: String },
    #[error("the table has no header line; the first line must name the columns, e.g. T,T_err,D,D_err,group")]
    NoHeader,
    #[error("the header has no column {0:?}; it needs T, T_err, D and D_err (group optional)")]
    MissingColumn(&'static str),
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

/// Column positions of the required fields and the optional group.
struct Columns {
    t: usize,
    t_err: usize,
    d: usize,
    d_err: usize,
    group: Option<usize>,
    /// A `steady` column (sweep tables): rows with `false` are left out.
    steady: Option<usize>,
    count: usize,
}

fn columns(names: &[String]) -> Result<Columns, TableError> {
    // each field under its short name, or the summary key a sweep table (`granvdf sweep merge`) uses
    let find = |n: &'static str, alias: &str| {
        names
            .iter()
            .position(|h| h == &n.to_ascii_lowercase() || h == alias)
            .ok_or(TableError::MissingColumn(n))
    };
    Ok(Columns {
        t: find("T", "temperature")?,
        t_err: find("T_err", "temperature_err")?,
        d: find("D", "diffusion")?,
        d_err: find("D_err", "diffusion_err")?,
        group: find("group", "particles").ok(),
        steady: names.iter().position(|h| h == "steady"),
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
    let mut r = crate::interop::csv::reader(text);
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
    let c = columns(&names)?;
    let mut out = Vec::new();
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
            continue;
        }
        let num = |k: usize, column: &'static str| {
            f(k).parse::<f64>().map_err(|_| TableError::NotANumber {
                line,
                column,
                text: f(k).into(),
            })
        };
        out.push(Point {
            t: num(c.t, "T")?,
            t_err: num(c.t_err, "T_err")?,
            d: num(c.d, "D")?,
            d_err: num(c.d_err, "D_err")?,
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
    Ok(out)
}

/// Reads and parses a CSV table file.
pub fn read_table(path: &Path) -> Result<Vec<Point>, TableError> {
    let text = std::fs::read_to_string(path).map_err(|e| TableError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_table(&text)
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
            parse_table("T,D,D_err\n").unwrap_err(),
            TableError::MissingColumn("T_err")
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
    fn a_quoted_group_with_a_comma_is_one_field() {
        let p =
            parse_table("T,T_err,D,D_err,group\n1,0.1,0.07,0.002,\"N=1000, mu=0.8\"\n").unwrap();
        assert_eq!(p[0].group, "N=1000, mu=0.8");
    }
}
