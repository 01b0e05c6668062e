//! Plain-text tables for the printed reports: left-aligned columns, numbers in scientific
//! notation, percentages.

/// A number in scientific notation with three digits (`0` for zero, `∞` for a non-finite value).
pub fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_finite() {
        format!("{v:.2e}")
    } else {
        "∞".into()
    }
}

/// A percentage with enough digits to tell a handful of pixels from none (or from all).
pub fn pct(v: f64) -> String {
    if v == 0.0 || v == 100.0 {
        format!("{v:.0} %")
    } else if !(0.01..=99.99).contains(&v) {
        format!("{v:.4} %")
    } else {
        format!("{v:.2} %")
    }
}

/// `s` padded with spaces to `n` characters.
pub fn pad(s: &str, n: usize) -> String {
    let len = s.chars().count();
    if len >= n {
        s.to_string()
    } else {
        format!("{s}{}", " ".repeat(n - len))
    }
}

/// Renders rows as left-aligned columns separated by two spaces.
pub fn columns(rows: &[Vec<String>]) -> String {
    let n = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..n)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in rows {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(c, s)| {
                if c + 1 == r.len() {
                    s.clone()
                } else {
                    pad(s, widths[c])
                }
            })
            .collect();
        out.push_str("  ");
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}
