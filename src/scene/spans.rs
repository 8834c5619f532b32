//! Where keys are in the scene file: an index of every key and array element
//! built from toml's spanned document, used to place errors.

use std::collections::BTreeMap;
use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::scene::error::Pos;

/// Key path -> where it was written (the key itself; for an array element, the
/// element; for an `[[array]]` table, its header).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpanMap {
    map: BTreeMap<String, Pos>,
}

impl SpanMap {
    /// The position of exactly this key path, if it was written in the file.
    pub fn get(&self, path: &str) -> Option<Pos> {
        self.map.get(path).copied()
    }

    /// Whether this key path was written in the file.
    pub fn contains(&self, path: &str) -> bool {
        self.map.contains_key(path)
    }

    /// The position of this key path or, when it was left out, of its nearest
    /// enclosing table or array that was written.
    pub fn locate(&self, path: &str) -> Option<Pos> {
        let mut p = path;
        loop {
            if let Some(pos) = self.get(p) {
                return Some(pos);
            }
            p = parent(p)?;
        }
    }

    pub(crate) fn insert(&mut self, path: String, pos: Pos) {
        self.map.entry(path).or_insert(pos);
    }
}

/// `a.b[2].c` -> `a.b[2]` -> `a.b` -> `a` -> None.
pub(crate) fn parent(path: &str) -> Option<&str> {
    if path.is_empty() {
        return None;
    }
    if path.ends_with(']') {
        let open = path.rfind('[')?;
        return Some(&path[..open]);
    }
    // The last '.' outside quotes.
    let mut in_quotes = false;
    let mut cut = None;
    for (i, c) in path.char_indices() {
        match c {
            '"' => in_quotes = !in_quotes,
            '.' if !in_quotes => cut = Some(i),
            '[' if !in_quotes => cut = Some(i),
            _ => {}
        }
    }
    Some(cut.map_or("", |i| &path[..i]))
}

/// A key as it appears in a path: bare when TOML allows, quoted otherwise.
pub(crate) fn key_segment(key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

pub(crate) fn join_key(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key_segment(key)
    } else {
        format!("{parent}.{}", key_segment(key))
    }
}

/// Byte offsets -> line and column.
/// The key of the table header on the line holding `offset` (`[a.b]`, `[[a]]`, unclosed or
/// not), as an error line shows it (a very long one cut, with its length); None when that
/// line is no header.
fn header_key(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text.get(..offset)?.rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("").trim_start();
    let inner = line.strip_prefix('[')?.trim_start_matches('[');
    let key = inner[..inner.find(']').unwrap_or(inner.len())].trim();
    if key.is_empty() {
        return None;
    }
    const SHOWN: usize = 60;
    Some(match key.char_indices().nth(SHOWN) {
        Some((cut, _)) => format!("{}... ({} bytes)", &key[..cut], key.len()),
        None => key.to_string(),
    })
}

pub(crate) struct Lines<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(text: &'a str) -> Self {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        Lines { text, starts }
    }

    pub(crate) fn pos(&self, offset: usize) -> Pos {
        let offset = offset.min(self.text.len());
        let line = self.starts.partition_point(|&s| s <= offset) - 1;
        let start = self.starts[line];
        let column = self
            .text
            .get(start..offset)
            .map_or(offset - start, |s| s.chars().count());
        Pos {
            line: line as u32 + 1,
            column: column as u32 + 1,
        }
    }

    pub(crate) fn line_of(&self, offset: usize) -> u32 {
        self.pos(offset).line
    }
}

/// One key or array element of the document.
#[derive(Clone, Debug)]
pub(crate) struct Entry {
    pub path: String,
    pub depth: usize,
    pub key_span: Option<Range<usize>>,
    pub value_span: Range<usize>,
}

impl Entry {
    /// Where an error about this entry points: its key, or the element itself.
    pub fn offset(&self) -> usize {
        self.key_span
            .as_ref()
            .map_or(self.value_span.start, |k| k.start)
    }
}

/// Every key and array element, with its spans, plus the first non-finite float.
pub(crate) struct DocIndex {
    pub entries: Vec<Entry>,
    /// (path, offset, literal) of each `nan`/`inf` float, in document order.
    pub non_finite: Vec<(String, usize, String)>,
}

impl DocIndex {
    pub(crate) fn build(root: &DeTable<'_>) -> DocIndex {
        let mut idx = DocIndex {
            entries: Vec::new(),
            non_finite: Vec::new(),
        };
        idx.table(root, "", 0);
        idx.non_finite.sort_by_key(|e| e.1);
        idx
    }

    fn table(&mut self, t: &DeTable<'_>, path: &str, depth: usize) {
        for (k, v) in t.iter() {
            let p = join_key(path, k.get_ref());
            self.entries.push(Entry {
                path: p.clone(),
                depth: depth + 1,
                key_span: Some(k.span()),
                value_span: v.span(),
            });
            self.value(v, &p, depth + 1);
        }
    }

    fn value(&mut self, v: &Spanned<DeValue<'_>>, path: &str, depth: usize) {
        match v.get_ref() {
            DeValue::Table(t) => self.table(t, path, depth),
            DeValue::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    let p = format!("{path}[{i}]");
                    self.entries.push(Entry {
                        path: p.clone(),
                        depth: depth + 1,
                        key_span: None,
                        value_span: e.span(),
                    });
                    self.value(e, &p, depth + 1);
                }
            }
            DeValue::Float(f) => {
                let finite = f.as_str().parse::<f64>().is_ok_and(f64::is_finite);
                if !finite {
                    self.non_finite.push((
                        path.to_string(),
                        v.span().start,
                        f.as_str().to_string(),
                    ));
                }
            }
            _ => {}
        }
    }

    /// The span map kept in the `Scene`.
    pub(crate) fn span_map(&self, lines: &Lines<'_>) -> SpanMap {
        let mut m = SpanMap::default();
        for e in &self.entries {
            m.insert(e.path.clone(), lines.pos(e.offset()));
        }
        m
    }

    /// The entry a serde error's span points at: a key, else the deepest entry
    /// whose value is exactly that span, else the deepest that contains it.
    pub(crate) fn entry_for_span(&self, span: &Range<usize>) -> Option<&Entry> {
        if let Some(e) = self
            .entries
            .iter()
            .find(|e| e.key_span.as_ref() == Some(span))
        {
            return Some(e);
        }
        if let Some(e) = self
            .entries
            .iter()
            .filter(|e| &e.value_span == span)
            .max_by_key(|e| e.depth)
        {
            return Some(e);
        }
        self.entries
            .iter()
            .filter(|e| {
                e.value_span.start <= span.start
                    && span.end <= e.value_span.end
                    && e.value_span.start < e.value_span.end
            })
            .max_by_key(|e| e.depth)
    }

    /// For a syntax error at `span`: the last key that starts on the same
    /// line at or before it; else the table whose header comes last before it,
    /// joined with the key written at the error (a duplicate key); else an
    /// entry whose value contains it.
    pub(crate) fn entry_near(&self, span: &Range<usize>, lines: &Lines<'_>) -> Option<String> {
        let offset = span.start;
        let line = lines.line_of(offset);
        if let Some(e) = self
            .entries
            .iter()
            .filter(|e| e.offset() <= offset && lines.line_of(e.offset()) == line)
            .max_by_key(|e| (e.offset(), e.depth))
        {
            return Some(e.path.clone());
        }
        // A header: `[a.b]` (its value span is the header, before its key) or
        // an `[[a]]` element.
        let is_header = |e: &Entry| match &e.key_span {
            Some(k) => k.start > e.value_span.start && k.start <= offset,
            None => lines
                .text
                .get(e.value_span.clone())
                .is_some_and(|t| t.starts_with("[[")),
        };
        let table = self
            .entries
            .iter()
            .filter(|e| e.value_span.start <= offset && is_header(e))
            .max_by_key(|e| (e.value_span.start, e.depth));
        // An error inside a header that did not parse (`[a.a. ... .a]` past the parser's
        // depth) after another table: the key is that header's own, not one joined to the
        // table before it.
        if table.is_some_and(|t| lines.line_of(t.value_span.start) != line) {
            if let Some(key) = header_key(lines.text, offset) {
                return Some(key);
            }
        }
        let written = lines.text.get(span.clone()).unwrap_or_default();
        let bare = !written.is_empty()
            && written
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        match (table, bare) {
            (Some(t), true) => Some(join_key(&t.path, written)),
            (None, true) => Some(key_segment(written)),
            (Some(t), false) => Some(t.path.clone()),
            (None, false) => self
                .entries
                .iter()
                .filter(|e| e.value_span.start <= offset && offset < e.value_span.end)
                .max_by_key(|e| e.depth)
                .map(|e| e.path.clone()),
        }
    }
}

/// Where each key path of `text` is written (an empty map for broken TOML).
pub(crate) fn span_map_of(text: &str) -> SpanMap {
    let lines = Lines::new(text);
    let (doc, _) = toml::de::DeTable::parse_recoverable(text);
    DocIndex::build(doc.get_ref()).span_map(&lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents() {
        assert_eq!(parent("a.b[2].c"), Some("a.b[2]"));
        assert_eq!(parent("a.b[2]"), Some("a.b"));
        assert_eq!(parent("a.b"), Some("a"));
        assert_eq!(parent("a"), Some(""));
        assert_eq!(parent(""), None);
        assert_eq!(parent("a.\"x.y\""), Some("a"));
    }

    #[test]
    fn line_and_column_count_characters() {
        let l = Lines::new("ab\nçdé = 1\n");
        assert_eq!(l.pos(0), Pos { line: 1, column: 1 });
        assert_eq!(l.pos(3), Pos { line: 2, column: 1 });
        // 'ç' and 'é' are two bytes each: byte 8 is the space after "çdé".
        assert_eq!(l.pos(8), Pos { line: 2, column: 4 });
        assert_eq!(l.pos(9), Pos { line: 2, column: 5 });
    }
}
