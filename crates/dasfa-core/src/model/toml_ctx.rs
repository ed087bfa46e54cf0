//! Error context shared by the TOML readers (model.toml and its `[linear]`
//! and `[reduction]` tables, scenario files): every message names the file,
//! the key and, when it can be found, the 1-based line.

use std::ops::Range;
use std::path::Path;

use crate::error::Error;

/// A TOML file being read: its path and text.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TomlSource<'a> {
    /// The file (for messages).
    pub path: &'a Path,
    /// Its text.
    pub text: &'a str,
}

impl<'a> TomlSource<'a> {
    /// The file `path` with contents `text`.
    pub fn new(path: &'a Path, text: &'a str) -> TomlSource<'a> {
        TomlSource { path, text }
    }

    /// 1-based line of the byte range `span` (0 for the empty span `0..0`,
    /// which `serde_spanned` gives to defaulted values).
    pub fn line(&self, span: &Range<usize>) -> usize {
        if span.start == 0 && span.end == 0 {
            return 0;
        }
        line_at(self.text, span.start)
    }

    /// The error for `key` whose value is at `span`.
    pub fn err(
        &self,
        key: impl Into<String>,
        span: &Range<usize>,
        msg: impl Into<String>,
    ) -> Error {
        self.error(key.into(), self.line(span), msg.into())
    }

    /// The error for the dotted `key` (`reduction.order`, `linear.inputs[2]`),
    /// its line found in the text ([`line_of_key`]; 0 when not found).
    pub fn key_err(&self, key: &str, msg: impl Into<String>) -> Error {
        self.error(key.to_string(), line_of_key(self.text, key), msg.into())
    }

    /// A syntax or schema error of the TOML parser, at its line.
    pub fn parse_error(&self, e: &toml::de::Error) -> Error {
        let line = e.span().map(|s| line_at(self.text, s.start)).unwrap_or(0);
        self.error(String::new(), line, e.message().to_string())
    }

    fn error(&self, key: String, line: usize, message: String) -> Error {
        Error::Model {
            path: self.path.to_path_buf(),
            key,
            line,
            message,
        }
    }
}

/// The error for the dotted `key` of the TOML file `path`, which is read again
/// (only now, to name the line; 0 when unreadable or not found).
pub(crate) fn key_error_in_file(path: &Path, key: &str, msg: impl Into<String>) -> Error {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    TomlSource::new(path, &text).key_err(key, msg)
}

/// 1-based line of byte offset `pos` of `text`.
fn line_at(text: &str, pos: usize) -> usize {
    let end = pos.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

/// 1-based line of the dotted `key` in `text`, 0 when not found: `TABLE.KEY`
/// (with an optional `[i]` on `KEY`) is the line of `KEY = ...` under the
/// header `[TABLE]`, else the line of `TABLE` itself; a one-part key is a
/// header `[KEY]` or a top-level `KEY = ...`. Keys inside arrays of tables
/// (`inputs[2].times`) are not looked up (0).
pub(crate) fn line_of_key(text: &str, key: &str) -> usize {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.is_empty() || parts[..parts.len() - 1].iter().any(|p| p.contains('[')) {
        return 0;
    }
    let strip = |p: &str| p.split('[').next().unwrap_or(p).to_string();
    let last = strip(parts[parts.len() - 1]);
    let table = parts[..parts.len() - 1].join(".");
    let header = |t: &str| {
        let t = t.trim();
        t.starts_with('[').then(|| {
            t.trim_start_matches('[')
                .trim_end_matches(']')
                .trim()
                .to_string()
        })
    };
    let is_key = |t: &str| t.trim().split(['=', ' ']).next() == Some(last.as_str());
    let mut inside = table.is_empty();
    for (i, l) in text.lines().enumerate() {
        if let Some(h) = header(l) {
            if table.is_empty() && h == last {
                return i + 1;
            }
            inside = !table.is_empty() && h == table;
            continue;
        }
        if inside && is_key(l) {
            return i + 1;
        }
    }
    if parts.len() > 1 {
        line_of_key(text, &parts[..parts.len() - 1].join("."))
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n\n[linear]\nangles = { a = 3 }\ninputs = [\"torque\"]\n\n[reduction]\nmethod = \"balanced\"\norder = 4\n\n[[inputs]]\ntimes = [0]\n";

    #[test]
    fn lines_of_keys() {
        assert_eq!(line_of_key(TEXT, "name"), 1);
        assert_eq!(line_of_key(TEXT, "linear"), 3);
        assert_eq!(line_of_key(TEXT, "linear.inputs[0]"), 5);
        assert_eq!(line_of_key(TEXT, "linear.angles.a"), 4);
        assert_eq!(line_of_key(TEXT, "reduction.order"), 9);
        assert_eq!(line_of_key(TEXT, "reduction.ordr"), 7);
        assert_eq!(line_of_key(TEXT, "inputs[0].times"), 0);
        assert_eq!(line_of_key(TEXT, "missing"), 0);
    }

    #[test]
    fn errors_name_file_key_and_line() {
        let p = Path::new("m.toml");
        let s = TomlSource::new(p, TEXT);
        let e = s.key_err("reduction.order", "bad").to_string();
        assert!(
            e.contains("m.toml") && e.contains("line 9") && e.contains("reduction.order"),
            "{e}"
        );
        let e = s.err("core.mass", &(12..13), "neg").to_string();
        assert!(e.contains("line 3") && e.contains("core.mass"), "{e}");
        let bad = toml::from_str::<toml::Table>("a = 1\nb = = 2\n").unwrap_err();
        let e = TomlSource::new(p, "a = 1\nb = = 2\n").parse_error(&bad);
        assert!(matches!(e, Error::Model { line: 2, .. }), "{e}");
    }
}
