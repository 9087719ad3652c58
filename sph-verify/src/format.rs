//! Formatting for reports and plots: numbers for humans and Markdown tables. A leaf module
//! (it imports nothing of the crate), so that `report` and `plot` can both use it.

/// Format a number for humans: 3-4 significant digits, scientific notation below 1e-3 and
/// from 1e4 on, trailing zeros trimmed, `failed` for NaN and infinities.
///
/// `fmt_num(0.012345) == "0.01235"`, `fmt_num(2.0) == "2"`, `fmt_num(1.5e-13) == "1.5e-13"`.
pub fn fmt_num(x: f64) -> String {
    if !x.is_finite() {
        return "failed".to_owned();
    }
    if x == 0.0 {
        return "0".to_owned();
    }
    let a = x.abs();
    if (1e-3..1e4).contains(&a) {
        let e = a.log10().floor() as i32;
        let decimals = (3 - e).max(0) as usize;
        trim_zeros(&format!("{x:.decimals$}"))
    } else {
        let s = format!("{x:.3e}");
        match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{}", trim_zeros(mantissa), exp),
            None => s,
        }
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

/// Format a duration in seconds for humans (`0.42 s`, `12.3 s`, `3.5e4 s`).
pub fn fmt_seconds(secs: f64) -> String {
    format!("{} s", fmt_num(secs))
}

/// One cell of a Markdown table: `|` escaped, newlines become spaces.
pub(crate) fn md_cell(s: &str) -> String {
    s.replace('|', "\\|")
        .replace("\r\n", " ")
        .replace(['\n', '\r'], " ")
}

/// A Markdown (GFM) table. `|` in cells is escaped, newlines become spaces; short rows are
/// padded, and a row longer than the header extends the header with empty column names.
pub fn md_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let ncols = rows.iter().map(Vec::len).max().unwrap_or(0).max(header.len());
    if ncols == 0 {
        return String::new();
    }
    let mut out = String::new();
    let line = |cells: &mut dyn Iterator<Item = String>| -> String {
        let v: Vec<String> = cells.collect();
        format!("| {} |\n", v.join(" | "))
    };
    out.push_str(&line(
        &mut (0..ncols).map(|i| md_cell(header.get(i).copied().unwrap_or(""))),
    ));
    out.push_str(&line(&mut (0..ncols).map(|_| "---".to_owned())));
    for row in rows {
        out.push_str(&line(
            &mut (0..ncols).map(|i| md_cell(row.get(i).map(String::as_str).unwrap_or(""))),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fmt_num_examples() {
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(2.0), "2");
        assert_eq!(fmt_num(0.0123456), "0.01235");
        assert_eq!(fmt_num(123.456), "123.5");
        assert_eq!(fmt_num(-1.5e-13), "-1.5e-13");
        assert_eq!(fmt_num(12346.0), "1.235e4");
        assert_eq!(fmt_num(f64::NAN), "failed");
        assert_eq!(fmt_num(f64::NEG_INFINITY), "failed");
    }

    #[test]
    fn md_table_shape() {
        let t = md_table(&["a", "b"], &[vec!["1".into(), "x|y".into()], vec!["2".into()]]);
        assert_eq!(t, "| a | b |\n| --- | --- |\n| 1 | x\\|y |\n| 2 |  |\n");
        assert_eq!(md_table(&[], &[]), "");
    }
}
