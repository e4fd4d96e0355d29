//! CSV through the csv crate: one reader setting for every table granvdf reads (comment lines
//! starting with '#', fields trimmed, quoted fields with commas) and one writer that quotes text
//! fields where they need it.

use std::path::Path;

/// A reader over CSV text: '#' starts a comment line, fields are trimmed, rows may differ in
/// length (the callers name the line that does).
pub fn reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes())
}

/// The columns `names` of a CSV file as numbers (NaN where a field is empty or says NaN); a row
/// too short for a column, or a field that is not a number, is an error naming the file and line.
pub fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut r = reader(&text);
    let head = r
        .headers()
        .map_err(|e| format!("{}: {e}", path.display()))?
        .clone();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            head.iter()
                .position(|h| h == *n)
                .ok_or_else(|| format!("{}: no column {n}", path.display()))
        })
        .collect::<Result<_, _>>()?;
    let mut cols = vec![Vec::new(); names.len()];
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        let line = rec.position().map_or(0, |p| p.line());
        for (c, &i) in idx.iter().enumerate() {
            let v = match rec.get(i) {
                None => {
                    return Err(format!(
                        "{} line {line}: {} fields, no `{}` (column {})",
                        path.display(),
                        rec.len(),
                        names[c],
                        i + 1
                    ))
                }
                Some("") => f64::NAN,
                Some(s) => s.parse().map_err(|_| {
                    format!(
                        "{} line {line}: `{s}` in column `{}` is not a number",
                        path.display(),
                        names[c]
                    )
                })?,
            };
            cols[c].push(v);
        }
    }
    Ok(cols)
}

/// CSV text of a header and rows, text fields quoted where they hold a comma, a quote or a line
/// break.
pub fn write_rows<I, R, S>(header: &[&str], rows: I) -> String
where
    I: IntoIterator<Item = R>,
    R: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    let mut w = csv::WriterBuilder::new()
        .flexible(false)
        .from_writer(Vec::new());
    w.write_record(header).expect("writing to memory");
    for row in rows {
        w.write_record(row)
            .expect("writing to memory (rows as long as the header)");
    }
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("UTF-8 fields")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_malformed_row_names_the_file_and_line() {
        let p = std::env::temp_dir().join(format!("granvdf-csv-{}.csv", std::process::id()));
        for (body, want) in [("1,2\n3\n", "line 4"), ("1,2\nx,4\n", "`x`")] {
            std::fs::write(&p, format!("# about\na,b\n{body}")).unwrap();
            let e = read_columns(&p, &["a", "b"]).unwrap_err();
            assert!(
                e.contains(&p.display().to_string()) && e.contains(want),
                "{e}"
            );
        }
        std::fs::write(&p, "a,b\n1,\nNaN,2\n").unwrap();
        let c = read_columns(&p, &["a", "b"]).unwrap();
        assert!(c[1][0].is_nan() && c[0][1].is_nan() && c[1][1] == 2.0);
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn text_with_commas_and_quotes_survives_a_round_trip() {
        let text = write_rows(
            &["run", "reason"],
            [vec!["a", "T = 1, 2 \"sigma\""], vec!["b", "plain"]],
        );
        assert!(text.contains("\"T = 1, 2 \"\"sigma\"\"\""), "{text}");
        let mut r = reader(&text);
        let rows: Vec<Vec<String>> = r
            .records()
            .map(|x| x.unwrap().iter().map(str::to_string).collect())
            .collect();
        assert_eq!(rows[0][1], "T = 1, 2 \"sigma\"");
        assert_eq!(rows[1], vec!["b", "plain"]);
    }
}
