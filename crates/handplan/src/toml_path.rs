//! Naming the field of a TOML error: the parser reports a byte span and a message (`invalid type:
//! boolean `true`, expected f64`, `duplicate key`, `unclosed array, expected `]``); users need the
//! dotted key that holds the span (`object.radius_m`, `fingers[2].coupling`) and the line.
//!
//! The key is found by a small scan of the text up to the span: table headers (`[a.b]`, `[[a]]`,
//! counted so that the second `[[fingers]]` is `fingers[1]`), `key = value` lines, and the nesting
//! of multi-line arrays and inline tables (so that `[-27, 27],` inside an array is not taken for a
//! header). Strings and comments are skipped.

/// A TOML array of exactly `N` items. The `toml` crate reads `[f64; 3]` from a longer array and
/// drops the rest without a word (`link_lengths_m = [0.054, 0.0384, 0.0267, 0.01]` would load);
/// this reads the array whole and refuses any other length, with serde's `invalid length`
/// message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Exact<T, const N: usize>(pub [T; N]);

impl<'de, T: serde::Deserialize<'de>, const N: usize> serde::Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let items = Vec::<T>::deserialize(deserializer)?;
        let count = items.len();
        items.try_into().map(Exact).map_err(|_| {
            serde::de::Error::invalid_length(count, &format!("an array of length {N}").as_str())
        })
    }
}

/// Three numbers (a point, a vector, angles).
pub(crate) type Triple = Exact<f64, 3>;

/// What a TOML parse error is about: the 1-based line, the field's dotted path and a one-line
/// reason.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Located {
    /// 1-based line of the span's start, when the parser gave a span.
    pub line: Option<usize>,
    /// The dotted key path (`object.radius_m`); `(document)` when the error is about the whole
    /// file (an empty or truncated one).
    pub field: String,
    /// The parser's message on one line, with a hint for syntax errors.
    pub reason: String,
}

/// Locates a `toml` deserialisation error in `text`.
pub(crate) fn locate(text: &str, error: &toml::de::Error) -> Located {
    let message = one_line(error.message());
    let span = error.span();
    let line = span.as_ref().map(|s| line_of(text, s.start));
    let (table, key) = match &span {
        Some(s) => key_at(text, s.start),
        None => (String::new(), None),
    };
    let quoted = message.split('`').nth(1).map(str::to_string);
    let join = |a: &str, b: &str| {
        if a.is_empty() {
            b.to_string()
        } else if b.is_empty() {
            a.to_string()
        } else {
            format!("{a}.{b}")
        }
    };
    let field = if message.starts_with("missing field") {
        // The span is the table that lacks the field.
        join(&table, quoted.as_deref().unwrap_or(""))
    } else if message.starts_with("unknown field") {
        join(&table, quoted.as_deref().unwrap_or(""))
    } else {
        join(&table, key.as_deref().unwrap_or(""))
    };
    let field = if field.is_empty() {
        "(document)".to_string()
    } else {
        field
    };
    let syntax = !(message.starts_with("invalid type")
        || message.starts_with("invalid value")
        || message.starts_with("invalid length")
        || message.starts_with("missing field")
        || message.starts_with("unknown field")
        || message.starts_with("unknown variant")
        || message.starts_with("duplicate key")
        || message.starts_with("data did not match"));
    let reason = if message.starts_with("duplicate key") {
        "is given twice; keep one".to_string()
    } else if syntax {
        format!("TOML syntax: {message}; see https://toml.io for the file syntax")
    } else {
        message
    };
    Located {
        line,
        field,
        reason,
    }
}

/// The 1-based line holding byte `offset` of `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The messages of the parser on one line.
pub(crate) fn one_line(message: &str) -> String {
    message.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The table path and the key (if any) whose line or value holds byte `offset`.
fn key_at(text: &str, offset: usize) -> (String, Option<String>) {
    let mut table = String::new();
    let mut array_tables: Vec<(String, usize)> = Vec::new();
    let mut key: Option<String> = None;
    // Nesting of `[`/`{` inside a value that spans lines.
    let mut depth = 0usize;
    let mut start = 0usize;
    for line in text.split_inclusive('\n') {
        let end = start + line.len();
        let trimmed = line.trim_start();
        if depth == 0 {
            if trimmed.starts_with("[[") {
                let name = header_name(trimmed, 2);
                let count = match array_tables.iter_mut().find(|(n, _)| *n == name) {
                    Some((_, c)) => {
                        *c += 1;
                        *c
                    }
                    None => {
                        array_tables.push((name.clone(), 0));
                        0
                    }
                };
                table = format!("{name}[{count}]");
                key = None;
            } else if trimmed.starts_with('[') {
                let name = header_name(trimmed, 1);
                // A sub-table of an array of tables (`[fingers.geometry]`) keeps its index.
                table = match array_tables
                    .iter()
                    .find(|(n, _)| name.starts_with(&format!("{n}.")))
                {
                    Some((n, c)) => format!("{n}[{c}]{}", &name[n.len()..]),
                    None => name,
                };
                key = None;
            } else if let Some(k) = assignment_key(trimmed) {
                key = Some(k);
                depth = nesting_after(trimmed.split_once('=').map_or("", |(_, v)| v), 0);
            } else if !trimmed.is_empty() && !trimmed.starts_with('#') {
                key = None;
            }
        } else {
            depth = nesting_after(line, depth);
        }
        if offset < end {
            break;
        }
        start = end;
    }
    (table, key)
}

fn header_name(trimmed: &str, brackets: usize) -> String {
    let inner = &trimmed[brackets..];
    let close = inner.find(']').unwrap_or(inner.len());
    inner[..close]
        .split('.')
        .map(|part| part.trim().trim_matches('"').trim_matches('\''))
        .collect::<Vec<_>>()
        .join(".")
}

/// `key` of a `key = value` line (bare, dotted or quoted keys).
fn assignment_key(trimmed: &str) -> Option<String> {
    let (key, _) = trimmed.split_once('=')?;
    let key = key.trim();
    let valid = !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '"' | '\'' | ' '));
    valid.then(|| {
        key.split('.')
            .map(|part| part.trim().trim_matches('"').trim_matches('\''))
            .collect::<Vec<_>>()
            .join(".")
    })
}

/// The nesting depth of brackets and braces after `text`, starting at `depth`; strings and
/// comments skipped.
fn nesting_after(text: &str, mut depth: usize) -> usize {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for c in text.chars() {
        if let Some(q) = quote {
            if escaped {
                escaped = false;
            } else if c == '\\' && q == '"' {
                escaped = true;
            } else if c == q {
                quote = None;
            }
            continue;
        }
        match c {
            '"' | '\'' => quote = Some(c),
            '#' => break,
            '[' | '{' => depth += 1,
            ']' | '}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    depth
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        format: String,
        object: Object,
        #[serde(default)]
        fingers: Vec<Finger>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Object {
        radius_m: Option<f64>,
        center_m: [f64; 3],
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Finger {
        name: String,
        ranges: Option<Vec<[f64; 2]>>,
        coupling: Option<f64>,
    }

    fn located(text: &str) -> Located {
        let error = toml::from_str::<Doc>(text).expect_err("the text is invalid");
        locate(text, &error)
    }

    const HEAD: &str = "format = \"x\"\n[object]\ncenter_m = [0, 0, 0]\n";

    #[test]
    fn type_errors_name_the_key_and_its_line() {
        let l = located("format = \"x\"\n[object]\nradius_m = true\ncenter_m = [0, 0, 0]\n");
        assert_eq!(l.field, "object.radius_m");
        assert_eq!(l.line, Some(3));
        assert!(l.reason.contains("expected f64"), "{}", l.reason);
        let l = located("format = \"x\"\n[object]\ncenter_m = [0, 0]\n");
        assert_eq!(l.field, "object.center_m");
    }

    #[test]
    fn duplicate_unknown_and_missing_keys_are_named() {
        let l = located(&format!("{HEAD}radius_m = 1\nradius_m = 2\n"));
        assert_eq!(l.field, "object.radius_m");
        assert_eq!(l.line, Some(5));
        assert!(l.reason.contains("twice"), "{}", l.reason);
        let l = located(&format!("{HEAD}colour = 1\n"));
        assert_eq!(l.field, "object.colour");
        let l = located("format = \"x\"\n");
        assert_eq!(l.field, "object");
        let l = located("format = \"x\"\n[object]\nradius_m = 1\n");
        assert_eq!(l.field, "object.center_m");
    }

    #[test]
    fn arrays_of_tables_are_counted_and_multiline_arrays_are_not_headers() {
        let text = format!(
            "{HEAD}[[fingers]]\nname = \"a\"\nranges = [\n  [0, 1],\n  [0, 1],\n]\n\
             [[fingers]]\nname = \"b\"\nranges = [\n  [0, 1],\n  [0, true],\n]\n"
        );
        let l = located(&text);
        assert_eq!(l.field, "fingers[1].ranges");
        assert_eq!(l.line, Some(14));
        let text = format!(
            "{HEAD}[[fingers]]\nname = \"a\"\n[[fingers]]\nname = \"b\"\ncoupling = \"x\"\n"
        );
        assert_eq!(located(&text).field, "fingers[1].coupling");
    }

    #[test]
    fn syntax_errors_say_so_and_keep_the_key() {
        let l = located("format = \"x\"\n[object]\ncenter_m = [0, 0, 0\n");
        assert!(l.reason.starts_with("TOML syntax"), "{}", l.reason);
        let l = located("format = \"x\"\n[object]\nradius_m = \n");
        assert_eq!(l.field, "object.radius_m");
        assert!(l.reason.starts_with("TOML syntax"), "{}", l.reason);
        // Brackets inside strings and comments do not nest.
        let text = "format = \"[[x\" # [\n[object]\nradius_m = \"a\"\ncenter_m = [0, 0, 0]\n";
        assert_eq!(located(text).field, "object.radius_m");
    }
}
