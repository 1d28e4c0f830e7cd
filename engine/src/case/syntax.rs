//! Turning TOML / serde errors into compact messages that give the line, the column, the
//! full key path (`material[0].youngModulus`) and, for unknown keys, the nearest known key.
//!
//! The toml crate reports a byte span but not the path with array indices, so the text is
//! parsed a second time into a tree of spanned keys ([`Node`]) and the path is the deepest
//! key or value whose span holds the error.

use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::ops::Range;
use toml::Spanned;

/// The shape of a TOML document with the spans of every key and value.
enum Node {
    Table(Vec<(Spanned<String>, Spanned<Node>)>),
    Array(Vec<Spanned<Node>>),
    Leaf,
}

impl<'de> Deserialize<'de> for Node {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NodeVisitor)
    }
}

struct NodeVisitor;

macro_rules! leaf {
    ($($name:ident: $t:ty),*) => {
        $(fn $name<E: serde::de::Error>(self, _v: $t) -> Result<Node, E> {
            Ok(Node::Leaf)
        })*
    };
}

impl<'de> Visitor<'de> for NodeVisitor {
    type Value = Node;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("any TOML value")
    }

    leaf!(visit_bool: bool, visit_i64: i64, visit_u64: u64, visit_f64: f64, visit_str: &str);

    fn visit_unit<E: serde::de::Error>(self) -> Result<Node, E> {
        Ok(Node::Leaf)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Node, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element::<Spanned<Node>>()? {
            items.push(item);
        }
        Ok(Node::Array(items))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Node, A::Error> {
        let mut entries = Vec::new();
        while let Some(key) = map.next_key::<Spanned<String>>()? {
            let value = map.next_value::<Spanned<Node>>()?;
            entries.push((key, value));
        }
        Ok(Node::Table(entries))
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// `material[0].youngsModulus`; keys that are not bare TOML keys are quoted.
fn format_path(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                let bare = !k.is_empty()
                    && k.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                if bare {
                    s.push_str(k);
                } else {
                    s.push_str(&format!("{k:?}"));
                }
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

fn holds(span: &Range<usize>, offset: usize) -> bool {
    (span.start <= offset && offset < span.end) || (span.start == offset && span.end == offset)
}

/// Deepest path whose key or value span holds `offset` (ties: the smaller span).
fn find_path(
    node: &Node,
    offset: usize,
    path: &mut Vec<Seg>,
    best: &mut Option<(Vec<Seg>, usize)>,
) {
    let consider = |p: &Vec<Seg>, span: Range<usize>, best: &mut Option<(Vec<Seg>, usize)>| {
        if !holds(&span, offset) {
            return;
        }
        let len = span.end - span.start;
        let better = match best {
            None => true,
            Some((bp, blen)) => p.len() > bp.len() || (p.len() == bp.len() && len < *blen),
        };
        if better {
            *best = Some((p.clone(), len));
        }
    };
    match node {
        Node::Table(entries) => {
            for (k, v) in entries {
                path.push(Seg::Key(k.get_ref().clone()));
                consider(path, k.span(), best);
                consider(path, v.span(), best);
                find_path(v.get_ref(), offset, path, best);
                path.pop();
            }
        }
        Node::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                path.push(Seg::Index(i));
                consider(path, v.span(), best);
                find_path(v.get_ref(), offset, path, best);
                path.pop();
            }
        }
        Node::Leaf => {}
    }
}

/// The key path at a byte offset of `text`, if the text is valid TOML.
fn path_at(text: &str, offset: usize) -> Option<Vec<Seg>> {
    let tree: Node = toml::from_str(text).ok()?;
    let mut best = None;
    find_path(&tree, offset, &mut Vec::new(), &mut best);
    best.map(|(p, _)| p)
}

/// 1-based line and column (in characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let mut start = offset;
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let col = before[line_start..].chars().count() + 1;
    (line, col)
}

/// The source line with a caret under the span, indented.
fn snippet(text: &str, span: &Range<usize>) -> String {
    let (line, col) = line_col(text, span.start);
    let src = text.lines().nth(line - 1).unwrap_or("");
    let src = src.trim_end_matches('\r');
    let width = text
        .get(span.start..span.end.min(text.len()))
        .map(|s| s.split('\n').next().unwrap_or("").chars().count())
        .unwrap_or(1)
        .clamp(1, src.chars().count().saturating_sub(col - 1).max(1));
    let num = line.to_string();
    let pad = " ".repeat(num.len());
    format!(
        "\n {num} | {src}\n {pad} | {}{}",
        " ".repeat(col - 1),
        "^".repeat(width)
    )
}

/// The names between backticks in a serde message ("unknown field `a`, expected one of `b`, `c`").
fn backticked(s: &str) -> Vec<&str> {
    s.split('`').skip(1).step_by(2).collect()
}

/// serde's "invalid value: integer `-5`, expected usize" (or "invalid type: floating
/// point `600.5`, …") in words: a count or an id is a whole number of 0 or more.
fn whole_number_message(raw: &str) -> Option<String> {
    let unsigned = [
        "expected usize",
        "expected u64",
        "expected u32",
        "expected u16",
    ];
    if !unsigned.iter().any(|u| raw.ends_with(u)) {
        return None;
    }
    let found = match backticked(raw).first() {
        Some(v) => v.to_string(),
        // "invalid type: string \"x\", expected usize"
        None => raw
            .split_once(": ")
            .and_then(|(_, r)| r.rsplit_once(", expected"))
            .map_or("the value", |(f, _)| f)
            .to_string(),
    };
    let why = if raw.contains("floating point") {
        "a fraction"
    } else if found.starts_with('-') {
        "negative"
    } else if raw.contains("integer") {
        "too large"
    } else {
        "not a number"
    };
    Some(format!(
        "must be a whole number of 0 or more (a count or an id), but {found} is {why}"
    ))
}

/// Build the message of a [`super::CaseError::Syntax`] from a toml error.
pub(crate) fn message(text: &str, err: &toml::de::Error) -> String {
    let raw = err.message().trim();
    let raw_one_line = raw
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    // Errors about the document root (a missing `version` or `[simulation]`, the only
    // required top-level keys and names no other table has) have no useful location.
    let root_missing = ["`version`", "`simulation`"]
        .iter()
        .any(|k| raw.strip_prefix("missing field ") == Some(k));
    let span = err.span().filter(|_| !root_missing);
    let Some(span) = span else {
        // Errors without a location are about the document root (e.g. a missing key).
        return match raw.strip_prefix("missing field ") {
            Some(rest) => format!(
                "missing key {} at the top level of the case file",
                rest.trim()
            ),
            None => raw_one_line,
        };
    };
    let (line, col) = line_col(text, span.start);
    let path = path_at(text, span.start);
    let where_ = format!("line {line}, column {col}");

    let body = if let Some(rest) = raw.strip_prefix("unknown field ") {
        unknown_key_message(rest, path.as_deref())
    } else if let Some(rest) = raw.strip_prefix("missing field ") {
        let table = path.as_ref().map(|p| format_path(p)).unwrap_or_default();
        if table.is_empty() {
            format!("missing key {}", rest.trim())
        } else {
            format!("missing key {} in `{table}`", rest.trim())
        }
    } else {
        let msg = if raw.starts_with("data did not match any variant of untagged enum Timestep") {
            "expected \"auto\" or a positive time step in seconds (a number)".to_string()
        } else if let Some(m) = whole_number_message(raw) {
            m
        } else {
            raw_one_line
        };
        match path.as_ref().map(|p| format_path(p)) {
            Some(p) if !p.is_empty() => format!("`{p}`: {msg}"),
            _ => msg,
        }
    };
    format!("{where_}: {body}{}", snippet(text, &span))
}

/// The message of toml's "unknown field `x`, expected one of `a`, `b`" (or "expected `a`",
/// "there are no fields"; `rest` is what follows "unknown field "), at the key path `path`
/// of the error: the unknown key, the table it is in, and the nearest known key, or the
/// known keys, or that the table takes none.
fn unknown_key_message(rest: &str, path: Option<&[Seg]>) -> String {
    let names = backticked(rest);
    let unknown = names.first().copied().unwrap_or("?");
    let expected: Vec<&str> = names.iter().skip(1).copied().collect();
    let parent = path
        .map(|p| match p.last() {
            Some(Seg::Key(k)) if k == unknown => &p[..p.len() - 1],
            _ => p,
        })
        .map(format_path)
        .unwrap_or_default();
    let in_ = if parent.is_empty() {
        "at the top level".to_string()
    } else {
        format!("in `{parent}`")
    };
    let mut m = format!("unknown key `{unknown}` {in_}");
    match super::validate::nearest(unknown, &expected) {
        Some(near) => m.push_str(&format!("; did you mean `{near}`?")),
        None if expected.is_empty() => m.push_str("; this table takes no keys"),
        None => m.push_str(&format!(
            "; known keys: {}",
            expected
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters() {
        let t = "a = 1\nbé = 2\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 6), (2, 1));
        assert_eq!(line_col(t, 9), (2, 3));
        assert_eq!(line_col(t, 1000), (3, 1));
    }

    #[test]
    fn path_with_indices() {
        let t = "[[m]]\nx = 1\n[[m]]\ny = { z = [1, 2] }\n";
        let off = t.find("z =").unwrap();
        let p = path_at(t, off).unwrap();
        assert_eq!(format_path(&p), "m[1].y.z");
    }
}
