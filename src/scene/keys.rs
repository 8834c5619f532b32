//! The keys the scene file accepts, as the parser itself knows them: every table is read with
//! `deny_unknown_fields`, so a probe with an unknown key makes serde list the table's fields
//! ("unknown key (expected one of ...)"). Each field is then probed in turn with an inline
//! table (and an array of one) holding an unknown key: where serde answers with that table's
//! fields, the field is itself a table and is walked the same way. Nothing here lists a key
//! by hand, so a field added to `raw.rs` appears here (and in the docs test) by itself.

use super::raw::RawScene;

/// The name of the key no table has, used to make serde list a table's fields.
const PROBE: &str = "zz_no_such_key";

/// One accepted key: its path from the file's top, tables of an array written as `[]`
/// (`materials[].filter.mag`), and whether it holds a table of keys of its own.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct AcceptedKey {
    pub path: String,
    pub is_table: bool,
}

/// One step of a key path: the key, and whether its value is an array of tables.
#[derive(Clone)]
struct Step {
    key: String,
    array: bool,
}

/// The TOML text that puts `innermost` (an inline value) at `path`, e.g. `a = [{ b = V }]`.
fn document(path: &[Step], innermost: &str) -> String {
    let mut value = innermost.to_string();
    for (i, step) in path.iter().enumerate().rev() {
        let wrapped = if step.array {
            format!("[{value}]")
        } else {
            value
        };
        value = if i == 0 {
            format!("{} = {wrapped}\n", step.key)
        } else {
            format!("{{ {} = {wrapped} }}", step.key)
        };
    }
    if path.is_empty() {
        format!("{PROBE} = 1\n")
    } else {
        value
    }
}

/// The fields serde lists for the table at `path`, or None when it is not a table there.
fn fields(path: &[Step]) -> Option<Vec<String>> {
    let text = document(path, &format!("{{ {PROBE} = 1 }}"));
    let message = match toml::from_str::<RawScene>(&text) {
        Ok(_) => return None,
        Err(e) => e.message().to_string(),
    };
    let rest = message.strip_prefix(&format!("unknown field `{PROBE}`"))?;
    // ", expected one of `a`, `b`", ", expected `a` or `b`", ", expected `a`", or
    // ", there are no fields": the names are every other backquoted piece.
    Some(
        rest.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect(),
    )
}

fn walk(path: &mut Vec<Step>, keys: &mut Vec<AcceptedKey>) {
    let Some(names) = fields(path) else { return };
    for name in names {
        let mut found = false;
        for array in [false, true] {
            path.push(Step {
                key: name.clone(),
                array,
            });
            let is_table = fields(path).is_some();
            if is_table {
                keys.push(AcceptedKey {
                    path: key_path(path),
                    is_table: true,
                });
                walk(path, keys);
            }
            path.pop();
            if is_table {
                found = true;
                break;
            }
        }
        if !found {
            path.push(Step {
                key: name,
                array: false,
            });
            keys.push(AcceptedKey {
                path: key_path(path),
                is_table: false,
            });
            path.pop();
        }
    }
}

fn key_path(path: &[Step]) -> String {
    let mut s = String::new();
    for (i, step) in path.iter().enumerate() {
        if i > 0 {
            s.push('.');
        }
        s.push_str(&step.key);
        if step.array && i + 1 < path.len() {
            s.push_str("[]");
        }
    }
    s
}

/// Every key the scene file accepts, tables included, sorted by path. A table in an array
/// of tables has `[]` after its name in the paths below it (`objects[].motion.rotate`); the
/// array's own entry is its bare name (`objects`).
pub fn accepted_keys() -> Vec<AcceptedKey> {
    let mut keys = Vec::new();
    walk(&mut Vec::new(), &mut keys);
    keys.sort();
    keys
}
