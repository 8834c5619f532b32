//! `key=value` overrides applied to a scene's TOML table before it is parsed, so the scene's
//! own validation still names the key (`output.samples=0` fails as `output.samples`).
//!
//! Keys are dotted paths as the scene errors write them: `output.width`, `camera.fov_y`,
//! `materials[1].shininess`, `objects[0].material`. Missing tables on the way are created;
//! array elements must exist. The value is TOML (`4`, `40.0`, `[0.0, 1.0, 0.0]`, `"red"`,
//! `{ kind = "checker" }`); a bare word that is not TOML (`weighted`) is taken as a string.
//! `specula check` cases and `--set` on the command line both come here.

/// The most segments a key may have, names and `[i]` indices counted alike. The deepest key
/// a scene has is a handful (`materials[2].filter.min` is 4); each segment is one level of
/// nested tables in the result, which the TOML writer and reader walk recursively, so an
/// unbounded key (10,000 segments) would overflow the stack, and its text (every nested
/// table's header repeats its whole path) would grow as the square of its length.
pub const MAX_KEY_SEGMENTS: usize = 32;

/// One segment of a key path: a table key, then any `[i]` indices. One pass over the key
/// (each character is looked at a bounded number of times), refused past
/// [`MAX_KEY_SEGMENTS`] before anything is built.
fn segments(key: &str) -> Result<Vec<(String, Vec<usize>)>, String> {
    // Every segment after the first starts with '.' or '[' (outside quotes): count them
    // first, so a key too deep is refused before its segments are made.
    let mut depth = 1usize;
    let mut quoted = false;
    for c in key.chars() {
        match c {
            '"' => quoted = !quoted,
            '.' | '[' if !quoted => depth += 1,
            _ => {}
        }
    }
    if depth > MAX_KEY_SEGMENTS {
        return Err(format!(
            "{depth} segments (a key has at most {MAX_KEY_SEGMENTS})"
        ));
    }
    let mut out = Vec::new();
    let mut rest = key;
    loop {
        let (name, after) = if let Some(q) = rest.strip_prefix('"') {
            let end = q.find('"').ok_or("an unclosed quote")?;
            (q[..end].to_string(), &q[end + 1..])
        } else {
            let end = rest.find(['.', '[']).unwrap_or(rest.len());
            (rest[..end].to_string(), &rest[end..])
        };
        if name.is_empty() {
            return Err("an empty key".into());
        }
        let mut idx = Vec::new();
        let mut after = after;
        while let Some(r) = after.strip_prefix('[') {
            let close = r.find(']').ok_or("an unclosed [")?;
            let i: usize = r[..close]
                .trim()
                .parse()
                .map_err(|_| format!("index {:?} is not a number", &r[..close]))?;
            idx.push(i);
            after = &r[close + 1..];
        }
        out.push((name, idx));
        if after.is_empty() {
            return Ok(out);
        }
        rest = after
            .strip_prefix('.')
            .ok_or_else(|| format!("unexpected {after:?}"))?;
    }
}

/// The value text as TOML, or as a string when it is a bare word TOML does not take.
fn parse_value(text: &str) -> Result<toml::Value, String> {
    let doc = format!("v = {text}");
    match toml::from_str::<toml::Table>(&doc) {
        Ok(mut t) => Ok(t.remove("v").expect("the key just written")),
        Err(e) => {
            let bare = !text.is_empty()
                && !text.contains(['"', '\'', '[', ']', '{', '}', '=', '\n'])
                && !text.starts_with(|c: char| c.is_ascii_digit() || c == '-' || c == '+');
            if bare {
                Ok(toml::Value::String(text.to_string()))
            } else {
                Err(format!(
                    "the value {text:?} is not TOML: {}",
                    e.message().replace('\n', " ")
                ))
            }
        }
    }
}

/// Set `key` to `value` in `table` from a `key=value` override. The error is one line that
/// names the key.
pub fn apply_override(table: &mut toml::Table, spec: &str) -> Result<(), String> {
    apply_override_key(table, spec).map(|_| ())
}

/// As [`apply_override`], returning the key it set.
pub(super) fn apply_override_key(table: &mut toml::Table, spec: &str) -> Result<String, String> {
    let (key, value) = spec
        .split_once('=')
        .ok_or_else(|| format!("override {spec:?}: expected key=value"))?;
    let key = key.trim();
    let fail = |m: String| format!("override {}: {m}", short_key(key));
    let segs = segments(key).map_err(fail)?;
    let value = parse_value(value.trim()).map_err(fail)?;
    let mut cur: &mut toml::Table = table;
    let mut path = String::new();
    let n = segs.len();
    for (k, (name, idx)) in segs.into_iter().enumerate() {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(&name);
        let last = k + 1 == n;
        if last && idx.is_empty() {
            cur.insert(name, value);
            return Ok(key.to_string());
        }
        let mut slot: &mut toml::Value = cur
            .entry(name)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        for (j, i) in idx.iter().enumerate() {
            let toml::Value::Array(a) = slot else {
                return Err(fail(format!("{path} is not an array")));
            };
            let len = a.len();
            slot = a
                .get_mut(*i)
                .ok_or_else(|| fail(format!("{path}[{i}] does not exist ({len} elements)")))?;
            path.push_str(&format!("[{i}]"));
            if last && j + 1 == idx.len() {
                *slot = value;
                return Ok(key.to_string());
            }
        }
        cur = match slot {
            toml::Value::Table(t) => t,
            _ => return Err(fail(format!("{path} is not a table"))),
        };
    }
    unreachable!("the last segment returns")
}

/// A key as an error line shows it: the whole key, or for a very long one its start and its
/// length (an error line stays one readable line).
fn short_key(key: &str) -> String {
    const SHOWN: usize = 60;
    match key.char_indices().nth(SHOWN) {
        Some((cut, _)) => format!("{}... ({} bytes)", &key[..cut], key.len()),
        None => key.to_string(),
    }
}

/// One override of a scene key and what the user wrote for it: `--set output.width=320`
/// is `{ spec: "output.width=320", origin: "--set output.width=320" }`, `--width 320` is
/// `{ spec: "output.width=320", origin: "--width 320" }`. Errors name the origin.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    pub spec: String,
    pub origin: String,
}

impl Override {
    /// A `--set KEY=VALUE`.
    pub fn set(spec: &str) -> Override {
        Override {
            spec: spec.to_string(),
            origin: format!("--set {}", spec.trim()),
        }
    }
}

/// Whether an error at `error_key` is about what the override of `key` set.
pub(super) fn covers(key: &str, error_key: &str) -> bool {
    error_key == key
        || error_key
            .strip_prefix(key)
            .is_some_and(|rest| rest.starts_with(['.', '[']))
}

/// "override KEY: MESSAGE" -> (KEY, MESSAGE).
pub(super) fn split_message(m: &str) -> (&str, &str) {
    m.strip_prefix("override ")
        .and_then(|r| r.split_once(": "))
        .unwrap_or(("", m))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(s: &str) -> toml::Table {
        toml::from_str(s).unwrap()
    }

    #[test]
    fn sets_nested_keys_creating_tables() {
        let mut t = table("[output]\nwidth = 64\n");
        apply_override(&mut t, "output.samples=4").unwrap();
        apply_override(&mut t, "output.width = 320").unwrap();
        apply_override(&mut t, "camera.fov_y=40").unwrap();
        apply_override(&mut t, "camera.position=[0.0, 1.0, 2.5]").unwrap();
        apply_override(&mut t, "output.transparency=weighted").unwrap();
        apply_override(&mut t, "output.color=\"rgba16f\"").unwrap();
        let want = table(
            "[output]\nwidth = 320\nsamples = 4\ntransparency = \"weighted\"\ncolor = \"rgba16f\"\n[camera]\nfov_y = 40\nposition = [0.0, 1.0, 2.5]\n",
        );
        assert_eq!(t, want);
    }

    #[test]
    fn indexes_arrays_of_tables() {
        let mut t = table("[[objects]]\nmesh = \"sphere\"\n[[objects]]\nmesh = \"plane\"\n");
        apply_override(&mut t, "objects[1].material=red").unwrap();
        apply_override(&mut t, "objects[0].translate=[1.0, 0.0, 0.0]").unwrap();
        assert_eq!(t["objects"][1]["material"].as_str(), Some("red"));
        assert_eq!(t["objects"][0]["translate"][0].as_float(), Some(1.0));
        let mut u = table("v = [1, 2]\n");
        apply_override(&mut u, "v[1]=5").unwrap();
        assert_eq!(u["v"][1].as_integer(), Some(5));
    }

    #[test]
    fn errors_name_the_key() {
        let mut t = table("[[objects]]\nmesh = \"sphere\"\n[output]\nwidth = 3\n");
        let e = |t: &mut toml::Table, s: &str| apply_override(t, s).unwrap_err();
        assert_eq!(
            e(&mut t, "objects[3].mesh=plane"),
            "override objects[3].mesh: objects[3] does not exist (1 elements)"
        );
        assert_eq!(
            e(&mut t, "output.width.x=1"),
            "override output.width.x: output.width is not a table"
        );
        assert_eq!(
            e(&mut t, "output[0].x=1"),
            "override output[0].x: output is not an array"
        );
        assert!(e(&mut t, "output.width").contains("expected key=value"));
        assert!(e(&mut t, "output.width=[1,").starts_with("override output.width: the value"));
        assert!(e(&mut t, "output..width=1").contains("an empty key"));
        assert!(e(&mut t, "objects[x].mesh=1").contains("not a number"));
        // Nothing half-applied changed the table's values.
        assert_eq!(t["output"]["width"].as_integer(), Some(3));
    }
}
