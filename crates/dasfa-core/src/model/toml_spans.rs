//! Where the keys of a TOML file are, taken from the parser's spans: the TOML
//! front of every spec (model.toml with its `[linear]` and `[reduction]`
//! tables, scenario files). A key path (`appendage[1].hinge.axis`) maps to
//! the 1-based line and column of its key; a key that is not in the file (a
//! missing or defaulted one) maps to the nearest enclosing key that is.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::error::Error;

/// The key spans of one parsed TOML file.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TomlSpans {
    path: PathBuf,
    /// Byte offset of the start of each line.
    line_starts: Vec<usize>,
    /// Key path -> byte span of its key (of the element, for array items);
    /// serialised in key order, so equal spans give equal bytes.
    #[serde(serialize_with = "sorted_keys")]
    keys: HashMap<String, Range<usize>>,
}

/// `keys` as a map in key order (a `HashMap` iterates in a random order).
fn sorted_keys<S: serde::Serializer>(
    keys: &HashMap<String, Range<usize>>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    let sorted: std::collections::BTreeMap<&String, &Range<usize>> = keys.iter().collect();
    serde::Serialize::serialize(&sorted, s)
}

impl TomlSpans {
    /// Parse `text` (the file `path`): its key spans and its value as a
    /// table, or the syntax error at its line (no key).
    pub fn parse(path: &Path, text: &str) -> Result<(TomlSpans, toml::Table), Error> {
        let mut spans = TomlSpans {
            path: path.to_path_buf(),
            line_starts: std::iter::once(0)
                .chain(text.match_indices('\n').map(|(i, _)| i + 1))
                .collect(),
            keys: HashMap::new(),
        };
        let root = DeTable::parse(text).map_err(|e| spans.syntax_error(&e))?;
        spans.walk_table("", root.get_ref());
        let table: toml::Table =
            serde::Deserialize::deserialize(toml::de::Deserializer::from(root))
                .map_err(|e: toml::de::Error| spans.syntax_error(&e))?;
        Ok((spans, table))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn walk_table(&mut self, prefix: &str, t: &DeTable<'_>) {
        for (k, v) in t.iter() {
            let key = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            self.keys.insert(key.clone(), k.span());
            self.walk_value(&key, v);
        }
    }

    fn walk_value(&mut self, key: &str, v: &Spanned<DeValue<'_>>) {
        match v.get_ref() {
            DeValue::Table(t) => self.walk_table(key, t),
            DeValue::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    let k = format!("{key}[{i}]");
                    self.keys.insert(k.clone(), x.span());
                    self.walk_value(&k, x);
                }
            }
            _ => {}
        }
    }

    /// The byte span of `key`, or of the nearest enclosing key in the file.
    pub fn span_of(&self, key: &str) -> Option<Range<usize>> {
        let mut k = key;
        loop {
            if let Some(s) = self.keys.get(k) {
                return Some(s.clone());
            }
            let cut = k.rfind(['.', '['])?;
            k = &k[..cut];
        }
    }

    /// 1-based `(line, column)` of byte offset `pos`.
    pub fn line_col(&self, pos: usize) -> (usize, usize) {
        let i = self.line_starts.partition_point(|s| *s <= pos).max(1) - 1;
        (i + 1, pos - self.line_starts[i] + 1)
    }

    /// 1-based line of `key` (of its nearest enclosing key; 0 when none is in the file).
    pub fn line_of(&self, key: &str) -> usize {
        self.span_of(key)
            .map(|s| self.line_col(s.start).0)
            .unwrap_or(0)
    }

    /// The error for `key` of this file, at its line.
    pub fn error(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        let key = key.into();
        Error::Model {
            path: self.path.clone(),
            line: self.line_of(&key),
            key,
            message: message.into(),
        }
    }

    /// A key error of a spec read from this file ([`Error::Spec`]) located
    /// in it (file and line); other errors unchanged.
    pub fn locate(&self, e: Error) -> Error {
        match e {
            Error::Spec { key, message } => self.error(key, message),
            other => other,
        }
    }

    /// A syntax error of the parser, at its line (no key).
    fn syntax_error(&self, e: &toml::de::Error) -> Error {
        Error::Model {
            path: self.path.clone(),
            key: String::new(),
            line: e.span().map(|s| self.line_col(s.start).0).unwrap_or(0),
            message: e.message().trim_end().to_string(),
        }
    }
}

/// Where a spec came from, to place its key errors: a TOML file (file and
/// line), or memory (the key path alone).
#[derive(Debug, Clone, Default)]
pub enum SpecOrigin {
    /// A TOML file.
    Toml(std::sync::Arc<TomlSpans>),
    /// A Python dict or a spec built in code.
    #[default]
    Memory,
}

impl SpecOrigin {
    /// `e` located in the file when the spec came from one ([`TomlSpans::locate`]).
    pub fn locate(&self, e: Error) -> Error {
        match self {
            SpecOrigin::Toml(s) => s.locate(e),
            SpecOrigin::Memory => e,
        }
    }

    /// The file, when the spec came from one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            SpecOrigin::Toml(s) => Some(s.path()),
            SpecOrigin::Memory => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"x\"\n\n[linear]\nangles = { a = 3 }\ninputs = [\"torque\"]\n\n[reduction]\nmethod = \"balanced\"\norder = 4\n\n[[inputs]]\ntimes = [0]\n\n[[inputs]]\ntimes = [1]\n";

    fn spans() -> TomlSpans {
        TomlSpans::parse(Path::new("m.toml"), TEXT).unwrap().0
    }

    #[test]
    fn lines_of_keys() {
        let s = spans();
        assert_eq!(s.line_of("name"), 1);
        assert_eq!(s.line_of("linear"), 3);
        assert_eq!(s.line_of("linear.inputs[0]"), 5);
        assert_eq!(s.line_of("linear.angles.a"), 4);
        assert_eq!(s.line_of("reduction.order"), 9);
        // a key not in the file: the line of its table
        assert_eq!(s.line_of("reduction.ordr"), 7);
        // keys inside arrays of tables
        assert_eq!(s.line_of("inputs[1].times"), 15);
        assert_eq!(s.line_of("inputs[1].channel"), 14);
        assert_eq!(s.line_of("missing"), 0);
        assert_eq!(s.line_col(TEXT.find("order").unwrap()), (9, 1));
        assert_eq!(s.line_col(TEXT.find("= 4").unwrap()), (9, 7));
    }

    #[test]
    fn errors_name_file_key_and_line() {
        let s = spans();
        let e = s.error("reduction.order", "bad").to_string();
        assert_eq!(e, "m.toml: line 9: key `reduction.order`: bad");
        let e = s
            .locate(Error::Spec {
                key: "linear.angles.a".into(),
                message: "neg".into(),
            })
            .to_string();
        assert_eq!(e, "m.toml: line 4: key `linear.angles.a`: neg");
        // a syntax error: the line alone, no empty key
        let e = TomlSpans::parse(Path::new("m.toml"), "a = 1\nb = = 2\n").unwrap_err();
        assert!(matches!(e, Error::Model { line: 2, .. }), "{e}");
        let e = e.to_string();
        assert!(
            e.starts_with("m.toml: line 2: ") && !e.contains("key ``"),
            "{e}"
        );
    }
}
