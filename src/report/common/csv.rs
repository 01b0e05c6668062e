//! CSV output the reports share, through the `csv` crate (quoting, line breaks in fields).

/// A CSV text: the header, then one record per row.
pub fn to_csv<R>(header: &[&str], rows: impl IntoIterator<Item = R>) -> String
where
    R: IntoIterator,
    R::Item: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(Vec::new());
    // Writing to memory cannot fail; the records are plain strings.
    let _ = w.write_record(header);
    for row in rows {
        let _ = w.write_record(row);
    }
    let bytes = w.into_inner().unwrap_or_default();
    String::from_utf8(bytes).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_commas_quotes_or_line_breaks_are_quoted() {
        let text = to_csv(
            &["a", "b"],
            [vec!["plain", "a,b"], vec!["say \"hi\"", "two\nlines"]],
        );
        assert_eq!(
            text,
            "a,b\nplain,\"a,b\"\n\"say \"\"hi\"\"\",\"two\nlines\"\n"
        );
    }
}
