//! Helpers to read a [`serde_json::Value`] field by field with precise error
//! locations, and to write JSON in a compact but readable layout.
use serde_json::{Map, Value};

use super::FormatError;

/// Parses `text` as JSON; malformed text or an out-of-range number gives a
/// one-line [`FormatError::Json`].
pub fn parse(text: &str) -> Result<Value, FormatError> {
    serde_json::from_str(text).map_err(|e| FormatError::Json(e.to_string()))
}

/// [`parse`], for a file whose document is one object (`what` names it in
/// the error): an array of the fields in order, which serde would read as
/// the struct, is refused.
pub fn parse_object(text: &str, what: &str) -> Result<Value, FormatError> {
    let v = parse(text)?;
    if v.is_object() {
        Ok(v)
    } else {
        Err(FormatError::Json(format!(
            "{what} is a JSON object, got {}",
            kind(&v)
        )))
    }
}

/// A short description of a value's JSON type, for error messages.
pub fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

pub use crate::task::error::{index, join};

/// A JSON object together with its location, to read fields from.
pub struct Obj<'a> {
    map: &'a Map<String, Value>,
    path: String,
}

impl<'a> Obj<'a> {
    /// Views `v` (located at `path`) as an object.
    pub fn new(v: &'a Value, path: &str) -> Result<Self, FormatError> {
        match v {
            Value::Object(map) => Ok(Obj {
                map,
                path: path.to_string(),
            }),
            other => Err(FormatError::invalid(
                path,
                format!("expected an object, got {}", kind(other)),
            )),
        }
    }

    /// Location of field `key`.
    pub fn path(&self, key: &str) -> String {
        join(&self.path, key)
    }

    /// Whether the field is present and not `null`.
    pub fn has(&self, key: &str) -> bool {
        self.optional(key).is_some()
    }

    /// The field, or `None` when absent or `null`.
    pub fn optional(&self, key: &str) -> Option<&'a Value> {
        match self.map.get(key) {
            None | Some(Value::Null) => None,
            Some(v) => Some(v),
        }
    }

    /// The field; absent or `null` is an error saying it is required.
    pub fn required(&self, key: &str) -> Result<&'a Value, FormatError> {
        self.optional(key)
            .ok_or_else(|| FormatError::invalid(self.path(key), "required field is missing"))
    }
}

/// `v` as an array.
pub fn array<'a>(v: &'a Value, path: &str) -> Result<&'a [Value], FormatError> {
    match v {
        Value::Array(items) => Ok(items),
        other => Err(FormatError::invalid(
            path,
            format!("expected an array, got {}", kind(other)),
        )),
    }
}

/// `v` as a string.
pub fn string(v: &Value, path: &str) -> Result<String, FormatError> {
    match v {
        Value::String(s) => Ok(s.clone()),
        other => Err(FormatError::invalid(
            path,
            format!("expected a string, got {}", kind(other)),
        )),
    }
}

/// `v` as a finite number.
pub fn number(v: &Value, path: &str) -> Result<f64, FormatError> {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(FormatError::invalid(path, "number is not finite")),
        },
        other => Err(FormatError::invalid(
            path,
            format!("expected a number, got {}", kind(other)),
        )),
    }
}

/// `v` as an integer.
pub fn integer(v: &Value, path: &str) -> Result<i64, FormatError> {
    match v {
        Value::Number(n) => n
            .as_i64()
            .ok_or_else(|| FormatError::invalid(path, format!("expected an integer, got {n}"))),
        other => Err(FormatError::invalid(
            path,
            format!("expected an integer, got {}", kind(other)),
        )),
    }
}

/// `v` as a non-negative integer (an index or a step).
pub fn index_value(v: &Value, path: &str) -> Result<usize, FormatError> {
    match v {
        Value::Number(n) => n
            .as_u64()
            .and_then(|u| usize::try_from(u).ok())
            .ok_or_else(|| FormatError::invalid(path, format!("expected a non-negative integer, got {n}"))),
        other => Err(FormatError::invalid(
            path,
            format!("expected a non-negative integer, got {}", kind(other)),
        )),
    }
}

/// `v` as an array of finite numbers.
pub fn numbers(v: &Value, path: &str) -> Result<Vec<f64>, FormatError> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(i, x)| number(x, &index(path, i)))
        .collect()
}

/// `v` as an array of non-negative integers.
pub fn indices(v: &Value, path: &str) -> Result<Vec<usize>, FormatError> {
    array(v, path)?
        .iter()
        .enumerate()
        .map(|(i, x)| index_value(x, &index(path, i)))
        .collect()
}

/// Writes `v` as indented JSON, except that arrays of scalars (a state row,
/// a list of indices) and objects holding only scalars and such arrays (a
/// goal, a cost) stay on one line.
pub fn to_pretty_compact(v: &Value) -> String {
    to_pretty_ordered(v, &[])
}

/// As [`to_pretty_compact`], but the fields of every object come in the
/// order of `order` (a `serde_json::Map` sorts them alphabetically); fields
/// not in `order` follow, alphabetically.
pub fn to_pretty_ordered(v: &Value, order: &[&str]) -> String {
    let mut out = String::new();
    write_value_ordered(v, 0, order, &mut out);
    out.push('\n');
    out
}

fn ordered<'a>(map: &'a Map<String, Value>, order: &[&str]) -> Vec<(&'a String, &'a Value)> {
    let mut fields: Vec<(&String, &Value)> = map.iter().collect();
    fields.sort_by_key(|(key, _)| order.iter().position(|o| o == key).unwrap_or(order.len()));
    fields
}

fn is_scalar(v: &Value) -> bool {
    !matches!(v, Value::Array(_) | Value::Object(_))
}

fn is_inline(v: &Value) -> bool {
    match v {
        Value::Array(items) => items.iter().all(is_scalar),
        Value::Object(map) => map.values().all(|x| match x {
            Value::Array(items) => items.iter().all(is_scalar),
            other => is_scalar(other),
        }),
        _ => true,
    }
}

fn write_inline(v: &Value, order: &[&str], out: &mut String) {
    match v {
        Value::Array(items) => {
            out.push('[');
            for (i, x) in items.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_inline(x, order, out);
            }
            out.push(']');
        }
        Value::Object(map) => {
            out.push('{');
            for (i, (key, x)) in ordered(map, order).into_iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                out.push_str(&Value::String(key.clone()).to_string());
                out.push_str(": ");
                write_inline(x, order, out);
            }
            out.push('}');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

fn write_value_ordered(v: &Value, depth: usize, order: &[&str], out: &mut String) {
    if is_inline(v) {
        write_inline(v, order, out);
        return;
    }
    let pad = "  ".repeat(depth + 1);
    let close = "  ".repeat(depth);
    match v {
        Value::Array(items) => {
            out.push_str("[\n");
            for (i, x) in items.iter().enumerate() {
                out.push_str(&pad);
                write_value_ordered(x, depth + 1, order, out);
                out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
            }
            out.push_str(&close);
            out.push(']');
        }
        Value::Object(map) => {
            out.push_str("{\n");
            for (i, (key, x)) in ordered(map, order).into_iter().enumerate() {
                out.push_str(&pad);
                out.push_str(&Value::String(key.clone()).to_string());
                out.push_str(": ");
                write_value_ordered(x, depth + 1, order, out);
                out.push_str(if i + 1 < map.len() { ",\n" } else { "\n" });
            }
            out.push_str(&close);
            out.push('}');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_keeps_rows_on_one_line_and_round_trips() {
        let v: Value = serde_json::json!({
            "a": [[1.0, 2.5], [3.0, -4.0]],
            "b": {"squared": [1, 2]},
            "c": [{"t": 1, "value": [0.5]}],
            "d": []
        });
        let text = to_pretty_compact(&v);
        assert!(text.contains("[1.0, 2.5]"), "{text}");
        assert!(text.contains("{\"squared\": [1, 2]}"), "{text}");
        let back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
        let text = to_pretty_ordered(&v, &["d", "c", "value", "t"]);
        assert!(text.starts_with("{\n  \"d\": [],\n  \"c\": [\n"), "{text}");
        assert!(text.contains("{\"value\": [0.5], \"t\": 1}"), "{text}");
    }

    #[test]
    fn errors_name_the_field() {
        let v: Value = serde_json::json!({"x": "a", "n": [1, "b"]});
        let obj = Obj::new(&v, "").unwrap();
        let e = number(obj.required("x").unwrap(), &obj.path("x")).unwrap_err();
        assert_eq!(e.to_string(), "x: expected a number, got a string");
        let e = numbers(obj.required("n").unwrap(), &obj.path("n")).unwrap_err();
        assert_eq!(e.to_string(), "n[1]: expected a number, got a string");
        let e = obj.required("missing").unwrap_err();
        assert_eq!(e.to_string(), "missing: required field is missing");
        assert!(parse("{")
            .unwrap_err()
            .to_string()
            .starts_with("not valid JSON: "));
    }
}
