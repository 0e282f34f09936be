//! The dotted key (`flow.reynolds`, `bodies[1].center[0]`) at a place in TOML text, so
//! that a value of the wrong type or an unknown key is refused by the key's name, not
//! only by its line.

use std::ops::Range;

use toml::de::{DeArray, DeTable, DeValue};

/// The dotted key of the innermost key or value whose text holds the byte offset `at`,
/// or `None` when the text is not TOML or nothing there holds it.
pub(crate) fn key_path_at(text: &str, at: usize) -> Option<String> {
    let doc = DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    in_table(doc.get_ref(), at, &mut path).then(|| join(&path))
}

/// One step of a key path: a table's key or an array's index.
enum Step {
    Key(String),
    Index(usize),
}

fn join(path: &[Step]) -> String {
    let mut out = String::new();
    for step in path {
        match step {
            Step::Key(k) if out.is_empty() => out.push_str(k),
            Step::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Step::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// Deeper than any case file nests; a hostile file's nesting is not followed further.
const MAX_DEPTH: usize = 64;

/// Depth first: a table's span from its header need not cover the keys under it, so
/// every entry is searched before the entry's own key and value are tried.
fn in_table(table: &DeTable, at: usize, path: &mut Vec<Step>) -> bool {
    if path.len() > MAX_DEPTH {
        return false;
    }
    for (key, value) in table {
        path.push(Step::Key(key.get_ref().to_string()));
        if in_value(value.get_ref(), at, path) || holds(key.span(), at) || holds(value.span(), at) {
            return true;
        }
        path.pop();
    }
    false
}

fn in_value(value: &DeValue, at: usize, path: &mut Vec<Step>) -> bool {
    match value {
        DeValue::Table(t) => in_table(t, at, path),
        DeValue::Array(a) => in_array(a, at, path),
        _ => false,
    }
}

fn in_array(array: &DeArray, at: usize, path: &mut Vec<Step>) -> bool {
    if path.len() > MAX_DEPTH {
        return false;
    }
    for (i, item) in array.iter().enumerate() {
        path.push(Step::Index(i));
        if in_value(item.get_ref(), at, path) || holds(item.span(), at) {
            return true;
        }
        path.pop();
    }
    false
}

fn holds(span: Range<usize>, at: usize) -> bool {
    span.contains(&at)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(text: &str, needle: &str) -> Option<String> {
        key_path_at(text, text.find(needle).unwrap())
    }

    #[test]
    fn names_the_key_of_a_value_in_a_table() {
        let text = "[case]\nname = \"a\"\n\n[flow]\nreynolds = \"x\"\nkeulegan_carpenter = 5\n";
        assert_eq!(at(text, "\"x\"").as_deref(), Some("flow.reynolds"));
        assert_eq!(at(text, "5").as_deref(), Some("flow.keulegan_carpenter"));
        assert_eq!(at(text, "reynolds").as_deref(), Some("flow.reynolds"));
    }

    #[test]
    fn names_arrays_of_tables_and_their_elements_by_index() {
        let text = "[[bodies]]\nname = \"a\"\n\n[[bodies]]\nname = \"b\"\ncenter = [3, \"y\"]\n";
        assert_eq!(at(text, "\"b\"").as_deref(), Some("bodies[1].name"));
        assert_eq!(at(text, "\"y\"").as_deref(), Some("bodies[1].center[1]"));
        assert_eq!(at(text, "\"a\"").as_deref(), Some("bodies[0].name"));
    }

    #[test]
    fn names_dotted_and_inline_keys() {
        let text = "run.periods = \"z\"\ntank = { length = 6, height = true }\n";
        assert_eq!(at(text, "\"z\"").as_deref(), Some("run.periods"));
        assert_eq!(at(text, "true").as_deref(), Some("tank.height"));
    }

    #[test]
    fn hostile_nesting_is_not_followed_to_its_end() {
        let text = format!("a = {}1{}\n", "[".repeat(500), "]".repeat(500));
        // toml may refuse the nesting itself; if it reads it, the walk stops at the cap
        if let Some(got) = key_path_at(&text, text.find('1').unwrap()) {
            assert!(got.starts_with("a[0]"), "{got}");
            assert!(got.matches('[').count() <= MAX_DEPTH + 1, "{got}");
        }
    }

    #[test]
    fn nothing_outside_a_key_or_not_toml() {
        assert_eq!(key_path_at("# a comment\n[flow]\n", 2), None);
        assert_eq!(key_path_at("[flow\n", 2), None);
    }
}
