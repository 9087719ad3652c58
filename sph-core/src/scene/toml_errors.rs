//! TOML errors -> SceneError: the line and column of an error and the dotted path of the
//! field it concerns.

use std::collections::HashMap;
use std::ops::Range;

use toml::de::{DeTable, DeValue};

use super::SceneError;

#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn render_path(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// 1-based line and column (in characters) of byte offset `off`.
fn line_col(text: &str, off: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    let off = off.min(bytes.len());
    let line = 1 + bytes[..off].iter().filter(|&&b| b == b'\n').count();
    let start = bytes[..off]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    // Count characters: every byte that is not a UTF-8 continuation byte starts one.
    let col = 1 + bytes[start..off].iter().filter(|&&b| (b & 0xC0) != 0x80).count();
    (line, col)
}

struct Best {
    depth: usize,
    len: usize,
    path: Vec<Seg>,
}

fn span_holds(span: &Range<usize>, err: &Range<usize>) -> bool {
    if err.is_empty() {
        // An empty span is the whole document's (e.g. a missing top-level table).
        return span == err;
    }
    span.start <= err.start && err.end <= span.end
}

fn consider(span: Range<usize>, path: &[Seg], err: &Range<usize>, best: &mut Option<Best>) {
    if !span_holds(&span, err) {
        return;
    }
    let better = match best {
        None => true,
        Some(b) => path.len() > b.depth || (path.len() == b.depth && span.len() < b.len),
    };
    if better {
        *best = Some(Best {
            depth: path.len(),
            len: span.len(),
            path: path.to_vec(),
        });
    }
}

fn walk_value(v: &DeValue<'_>, path: &mut Vec<Seg>, err: &Range<usize>, best: &mut Option<Best>) {
    match v {
        DeValue::Table(t) => walk_table(t, path, err, best),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                consider(item.span(), path, err, best);
                walk_value(item.get_ref(), path, err, best);
                path.pop();
            }
        }
        _ => {}
    }
}

fn walk_table(t: &DeTable<'_>, path: &mut Vec<Seg>, err: &Range<usize>, best: &mut Option<Best>) {
    for (k, v) in t.iter() {
        path.push(Seg::Key(k.get_ref().to_string()));
        consider(k.span(), path, err, best);
        consider(v.span(), path, err, best);
        walk_value(v.get_ref(), path, err, best);
        path.pop();
    }
}

/// The deepest key or value of the parsed document whose source span holds `err`. (Spans of
/// `[table]` and `[[array]]` headers cover the header only, so the whole tree is searched.)
fn locate(root: &DeTable<'_>, err: &Range<usize>) -> Vec<Seg> {
    let mut best = None;
    walk_table(root, &mut Vec::new(), err, &mut best);
    best.map(|b| b.path).unwrap_or_default()
}

/// For a syntax error (no parsed document): the path of the table header above the error and
/// the key on the error line, read from the text.
fn syntax_path(text: &str, off: usize) -> Vec<Seg> {
    let mut off = off.min(text.len());
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let line_start = text[..off].rfind('\n').map_or(0, |i| i + 1);
    let mut counts: HashMap<String, usize> = HashMap::new();
    let header_path = |name: &str, counts: &HashMap<String, usize>| {
        let mut path = Vec::new();
        let mut prefix = String::new();
        for part in name.split('.') {
            let part = part.trim().trim_matches('"');
            if !prefix.is_empty() {
                prefix.push('.');
            }
            prefix.push_str(part);
            path.push(Seg::Key(part.to_string()));
            if let Some(&c) = counts.get(&prefix) {
                path.push(Seg::Index(c.saturating_sub(1)));
            }
        }
        path
    };
    // `[name]` or `[[name]]`; an unclosed header is read up to the first space or comment.
    let parse_header = |t: &str| -> Option<(bool, String)> {
        let (array, rest) = if let Some(rest) = t.strip_prefix("[[") {
            (true, rest)
        } else {
            (false, t.strip_prefix('[')?)
        };
        let end = rest.find([']', '#', ' ', '\t']).unwrap_or(rest.len());
        Some((array, rest[..end].trim().to_string()))
    };
    let mut current = Vec::new();
    for line in text[..line_start].lines() {
        if let Some((array, name)) = parse_header(line.trim()) {
            if array {
                let child = format!("{name}.");
                counts.retain(|k, _| !k.starts_with(&child));
                *counts.entry(name.clone()).or_insert(0) += 1;
            }
            current = header_path(&name, &counts);
        }
    }
    // The error line; at a blank line (e.g. an error reported at the end of the file), the
    // last non-blank line before it.
    let mut line = text[line_start..].lines().next().unwrap_or("").trim();
    let mut previous = false;
    if line.is_empty() {
        if let Some(prev) = text[..line_start]
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| !l.is_empty())
        {
            line = prev;
            previous = true;
        }
    }
    if let Some((array, name)) = parse_header(line) {
        if previous {
            // Already counted above.
            return current;
        }
        if array {
            *counts.entry(name.clone()).or_insert(0) += 1;
        }
        return header_path(&name, &counts);
    }
    if let Some(eq) = line.find('=') {
        let key = line[..eq].trim();
        if !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-. \"".contains(c))
        {
            for part in key.split('.') {
                current.push(Seg::Key(part.trim().trim_matches('"').to_string()));
            }
        }
    }
    current
}

/// The field a serde "missing field `x`" / "unknown field `x`" message names.
fn named_field(msg: &str) -> Option<&str> {
    let rest = msg
        .strip_prefix("missing field `")
        .or_else(|| msg.strip_prefix("unknown field `"))?;
    rest.split('`').next()
}

pub(super) fn toml_error(
    source: &str,
    text: &str,
    doc: Option<&DeTable<'_>>,
    e: &toml::de::Error,
) -> SceneError {
    let msg = e.message().trim().replace('\n', "; ");
    let span = e.span();
    let mut path = match (&span, doc) {
        (Some(s), Some(doc)) => locate(doc, s),
        (Some(s), None) => syntax_path(text, s.start),
        (None, _) => Vec::new(),
    };
    if let Some(name) = named_field(&msg) {
        if path.last() != Some(&Seg::Key(name.to_string())) {
            path.push(Seg::Key(name.to_string()));
        }
    }
    let reason = match span {
        // An empty span of a syntax error is a position; of a data error, the whole document.
        Some(s) if !s.is_empty() || doc.is_none() => {
            let (l, c) = line_col(text, s.start);
            format!("{msg} (line {l}, column {c})")
        }
        _ => msg,
    };
    SceneError {
        file: source.to_string(),
        field: render_path(&path),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::super::test_scenes::*;
    use super::super::*;

    /// Errors the TOML reader finds: syntax, wrong types, unknown and missing fields.
    #[test]
    fn toml_errors_name_the_field() {
        let cases: &[(&str, &str, &str, &str)] = &[
            ("dx = 1.0", "dx = \"one\"", "discretisation.dx", "invalid type"),
            (
                "dimension = 2",
                "dimension = 2.0",
                "scene.dimension",
                "invalid type",
            ),
            (
                "dimension = 2",
                "dimension = 2\ncolour = \"red\"",
                "scene.colour",
                "unknown field",
            ),
            ("[time]", "[tiem]\nend = 1.0\n[time]", "tiem", "unknown field"),
            ("dx = 1.0\n", "", "discretisation.dx", "missing field `dx`"),
            ("end = 1.0\n", "", "time.end", "missing field `end`"),
            (
                "velocity = [0.0, -1.0]",
                "velocity = [0.0, \"down\"]",
                "bodies[1].velocity[1]",
                "invalid type",
            ),
            (
                "velocity = [0.0, -1.0]",
                "velocity = -1.0",
                "bodies[1].velocity",
                "invalid type",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0], colour = 1",
                "bodies[1].shapes[0].colour",
                "unknown field",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"boxx\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "bodies[1].shapes[0].type",
                "unknown variant",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"disk\", centre = [0.0, 4.0], radius = \"big\"",
                "bodies[1].shapes[0].radius",
                "invalid type",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensorial\"",
                "discretisation.smoothing",
                "unknown variant",
            ),
            (
                "correction = \"fpm\"",
                "correction = 3",
                "discretisation.correction",
                "",
            ),
            (
                "eos = { type = \"linear\", bulk_modulus = 1e9 }",
                "eos = { type = \"linear\" }",
                "materials[1].eos.bulk_modulus",
                "missing field",
            ),
            (
                "eos = { type = \"linear\", bulk_modulus = 1e9 }",
                "eos = { type = \"linear\", bulk_modulus = 1e9, c0 = 1.0 }",
                "materials[1].eos.c0",
                "unknown field",
            ),
            (
                "eos = { type = \"linear\", bulk_modulus = 1e9 }",
                "eos = { type = \"stiffened-gas\" }",
                "materials[1].eos.type",
                "unknown variant",
            ),
            (
                "kind = \"fixed\"",
                "kind = \"glued\"",
                "groups[0].kind",
                "unknown variant",
            ),
            (
                "[[walls]]",
                "[output]\nvtk = \"yes\"\n[[walls]]",
                "output.vtk",
                "invalid type",
            ),
            (
                "[[walls]]",
                "[contact]\nmode = \"sticky\"\n[[walls]]",
                "contact.mode",
                "unknown variant",
            ),
            (
                "[[walls]]",
                "[viscosity]\nlinear = 0.5\n[[walls]]",
                "viscosity.quadratic",
                "missing field",
            ),
            (
                "[[walls]]",
                "[stabilisation]\nhourglas = 0.1\n[[walls]]",
                "stabilisation.hourglas",
                "unknown field",
            ),
            (
                "[[walls]]",
                "[stabilisation]\nhourglass = \"on\"\n[[walls]]",
                "stabilisation.hourglass",
                "",
            ),
            ("normal = [0.0, 2.0]\n", "", "walls[0].normal", "missing field"),
            (
                "[scene]\nname = \"base\"\n",
                "[scene]\n",
                "scene.name",
                "missing field",
            ),
            (
                "dimension = 2",
                "dimension = 99999999999999999999",
                "scene.dimension",
                "",
            ),
            // Syntax errors: located by the text around them.
            ("dx = 1.0", "dx = 1.0.0", "discretisation.dx", "line "),
            ("dx = 1.0", "dx = ", "discretisation.dx", "line "),
            ("[time]", "[time", "time", "line "),
            (
                "normal = [0.0, 2.0]",
                "normal = [0.0, 2.0",
                "walls[0].normal",
                "line ",
            ),
            ("dx = 1.0", "dx = 1.0\ndx = 2.0", "discretisation.dx", "line "),
        ];
        for (from, to, field, word) in cases {
            let text = edit(from, to);
            let e = parse(&text).expect_err(&format!("{from:?} -> {to:?} should fail"));
            assert_eq!(&e.field, field, "{from:?} -> {to:?}: {e}");
            assert!(e.reason.contains(word), "{from:?} -> {to:?}: {e}");
        }
        // Positions are reported.
        let e = parse(&edit("dx = 1.0", "dx = \"one\"")).unwrap_err();
        let line = BASE.lines().position(|l| l.starts_with("dx = ")).unwrap() + 1;
        assert!(e.reason.ends_with(&format!("(line {line}, column 6)")), "{e}");
        // Empty and missing sections.
        let e = parse("").unwrap_err();
        assert_eq!(e.field, "scene", "{e}");
        let e = parse("[scene]\nname = \"x\"\ndimension = 2\n").unwrap_err();
        assert_eq!(e.field, "discretisation", "{e}");
    }

    /// No input panics: every truncation of a valid file, and every single-byte corruption at
    /// a sample of positions, gives a scene or a SceneError.
    #[test]
    fn never_panics_on_mangled_input() {
        let text = BASE;
        let mut errors = 0;
        for cut in (0..=text.len()).filter(|&i| text.is_char_boundary(i)) {
            if parse(&text[..cut]).is_err() {
                errors += 1;
            }
        }
        assert!(errors > 0);
        let bytes = text.as_bytes();
        for pos in (0..bytes.len()).step_by(3) {
            for b in [b'"', b'[', b'=', b'\n', b'-', b'9', b'x', 0xFF] {
                let mut m = bytes.to_vec();
                m[pos] = b;
                if let Ok(s) = String::from_utf8(m) {
                    let _ = parse(&s);
                }
            }
        }
        // Absurd but syntactically valid values.
        for (from, to) in [
            ("dx = 1.0", "dx = 1e-300"),
            ("dx = 1.0", "dx = 1e300"),
            ("max = [2.0, 8.0]", "max = [1e308, 8.0]"),
            ("h_over_dx = 1.3", "h_over_dx = 1e308"),
            ("[time]", "[domain]\nperiodic = { x = [-1e308, 1e308] }\n[time]"),
            ("[time]", "[domain]\nperiodic = { x = [-inf, inf] }\n[time]"),
            ("end = 1.0", "end = 1.0\noutput_every = 1e-300"),
        ] {
            let s = parse(&edit(from, to));
            if let Ok(s) = s {
                let _ = s.output_schedule();
            }
        }
        assert!(Scene::from_file(Path::new("/nonexistent/scene.toml")).is_err());
        // Deep nesting (the reader's recursion limit) and a long line.
        for depth in [50, 100_000] {
            let deep = format!("{}\nx = {}{}\n", BASE, "[".repeat(depth), "]".repeat(depth));
            assert!(parse(&deep).is_err());
            let deep = format!(
                "{}\nx = {}1{}\n",
                BASE,
                "{ a = ".repeat(depth),
                " }".repeat(depth)
            );
            assert!(parse(&deep).is_err());
        }
        assert!(parse(&format!("{BASE}\n# {}\n", "é".repeat(100_000))).is_ok());
    }
}
