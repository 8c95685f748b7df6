//! The reader of perimo's MCAP logs: every JSON topic as columns, for
//! numpy (`perimo.read_log`) and the tests.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::read::Options as McapOptions;
use serde_json::Value;

use crate::McapLogError;

/// One field of one message, flattened.
#[derive(Debug, Clone)]
enum Leaf {
    Scalar(f64),
    /// A JSON integer (kept as one: counts, indices, DOFs).
    Int(i64),
    Vector(Vec<f64>),
    Text(String),
    Other(Value),
}

/// `{"sec", "nsec"}` (a Foxglove time) as seconds.
fn as_time(m: &serde_json::Map<String, Value>) -> Option<f64> {
    if m.len() != 2 {
        return None;
    }
    let sec = m.get("sec")?.as_f64()?;
    let nsec = m.get("nsec")?.as_f64()?;
    Some(sec + 1e-9 * nsec)
}

/// `{"x", "y", "z"}` or `{"x", "y", "z", "w"}` (a Foxglove vector or
/// quaternion) as `[x, y, z(, w)]`.
fn as_xyzw(m: &serde_json::Map<String, Value>) -> Option<Vec<f64>> {
    let keys: &[&str] = match m.len() {
        3 => &["x", "y", "z"],
        4 => &["x", "y", "z", "w"],
        _ => return None,
    };
    keys.iter().map(|k| m.get(*k)?.as_f64()).collect()
}

/// A list of flat records (every item an object of numbers and strings, as
/// `foxglove.JointStates`' `joints`): one column per key, `prefix.key`,
/// holding the items' values (numbers as a vector). True when it was one.
fn flatten_records(prefix: &str, items: &[Value], out: &mut Fields) -> bool {
    let flat = |i: &Value| {
        i.as_object()
            .is_some_and(|m| m.values().all(|v| v.is_number() || v.is_string()))
    };
    let Some(first) = items.first().and_then(Value::as_object) else {
        return false;
    };
    if !items.iter().all(flat) {
        return false;
    }
    for k in first.keys() {
        let values: Vec<Value> = items
            .iter()
            .map(|i| i.get(k).cloned().unwrap_or(Value::Null))
            .collect();
        let leaf = if values.iter().all(Value::is_number) {
            Leaf::Vector(values.iter().filter_map(Value::as_f64).collect())
        } else {
            Leaf::Other(Value::Array(values))
        };
        out.push((format!("{prefix}.{k}"), leaf));
    }
    true
}

fn flatten(prefix: &str, v: &Value, out: &mut Fields) {
    if let Value::Array(items) = v
        && !prefix.is_empty()
        && flatten_records(prefix, items, out)
    {
        return;
    }
    let leaf = match v {
        Value::Number(n) => match n.as_i64() {
            Some(i) => Leaf::Int(i),
            None => Leaf::Scalar(n.as_f64().unwrap_or(f64::NAN)),
        },
        Value::Bool(b) => Leaf::Scalar(f64::from(u8::from(*b))),
        Value::String(s) => Leaf::Text(s.clone()),
        Value::Array(items) if items.iter().all(Value::is_number) => Leaf::Vector(
            items
                .iter()
                .map(|x| x.as_f64().unwrap_or(f64::NAN))
                .collect(),
        ),
        Value::Object(m) => {
            if let Some(t) = as_time(m) {
                Leaf::Scalar(t)
            } else if let Some(v) = as_xyzw(m) {
                Leaf::Vector(v)
            } else {
                for (k, item) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, item, out);
                }
                return;
            }
        }
        other => Leaf::Other(other.clone()),
    };
    out.push((prefix.to_owned(), leaf));
}

/// One message, flattened: `(key, value)` in the message's order.
type Fields = Vec<(String, Leaf)>;

/// A column of one topic: every message's value of one key.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// One number per message (times as seconds).
    Scalars(Vec<f64>),
    /// One integer per message (every message's value a JSON integer).
    Ints(Vec<i64>),
    /// `width` numbers per message, row-major: (data, width).
    Vectors(Vec<f64>, usize),
    /// One string per message.
    Texts(Vec<String>),
    /// Anything else (lists of entities, ragged lists), one JSON value per message.
    Objects(Vec<Value>),
}

/// Every topic of a log: topic → its columns `(field, column)`, `log_time`
/// (s) first, nested field names joined with dots.
pub type Columns = BTreeMap<String, Vec<(String, Column)>>;

fn leaf_value(l: Option<&Leaf>) -> Value {
    match l {
        None => Value::Null,
        Some(Leaf::Scalar(x)) => {
            serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number)
        }
        Some(Leaf::Int(i)) => Value::from(*i),
        Some(Leaf::Vector(v)) => Value::Array(
            v.iter()
                .map(|x| serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number))
                .collect(),
        ),
        Some(Leaf::Text(s)) => Value::String(s.clone()),
        Some(Leaf::Other(v)) => v.clone(),
    }
}

fn column(cells: &[Option<Leaf>]) -> Column {
    if cells.iter().all(|c| matches!(c, Some(Leaf::Int(_)))) {
        return Column::Ints(
            cells
                .iter()
                .map(|c| match c {
                    Some(Leaf::Int(i)) => *i,
                    _ => unreachable!("checked above"),
                })
                .collect(),
        );
    }
    // Numbers of both kinds (an integral float is written as an integer):
    // floats.
    let number = |c: &Option<Leaf>| match c {
        Some(Leaf::Scalar(x)) => Some(*x),
        Some(Leaf::Int(i)) => Some(*i as f64),
        _ => None,
    };
    if cells.iter().all(|c| number(c).is_some()) {
        return Column::Scalars(cells.iter().filter_map(number).collect());
    }
    if let Some(Some(Leaf::Vector(first))) = cells.first() {
        let w = first.len();
        if w > 0
            && cells
                .iter()
                .all(|c| matches!(c, Some(Leaf::Vector(v)) if v.len() == w))
        {
            let mut data = Vec::with_capacity(cells.len() * w);
            for c in cells {
                if let Some(Leaf::Vector(v)) = c {
                    data.extend_from_slice(v);
                }
            }
            return Column::Vectors(data, w);
        }
    }
    if cells.iter().all(|c| matches!(c, Some(Leaf::Text(_)))) {
        return Column::Texts(
            cells
                .iter()
                .map(|c| match c {
                    Some(Leaf::Text(s)) => s.clone(),
                    _ => unreachable!("checked above"),
                })
                .collect(),
        );
    }
    Column::Objects(cells.iter().map(|c| leaf_value(c.as_ref())).collect())
}

/// Every topic of an MCAP log as columns. A log whose writer was killed is
/// read up to its last complete chunk.
pub fn read_columns(path: &Path) -> Result<Columns, McapLogError> {
    let file_err = |reason: String| McapLogError::Read {
        path: path.to_owned(),
        reason,
    };
    let buf = std::fs::read(path).map_err(|e| file_err(e.to_string()))?;
    // IgnoreEndMagic: a log whose writer was killed is readable up to its
    // last closed chunk (see the writer).
    let stream = mcap::MessageStream::new_with_options(&buf, McapOptions::IgnoreEndMagic.into())
        .map_err(|e| file_err(format!("not an MCAP file: {e}")))?;
    // Per topic: the message log times and the flattened messages.
    let mut topics: BTreeMap<String, (Vec<f64>, Vec<Fields>)> = BTreeMap::new();
    for msg in stream {
        let msg = match msg {
            Ok(m) => m,
            // A truncated tail (a killed writer): keep what was read.
            Err(mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc) => break,
            Err(e) => return Err(file_err(format!("malformed MCAP: {e}"))),
        };
        if msg.channel.message_encoding != "json" {
            continue;
        }
        let v: Value = serde_json::from_slice(&msg.data).map_err(|e| {
            file_err(format!(
                "a message on {} is not JSON: {e}",
                msg.channel.topic
            ))
        })?;
        let mut fields = Vec::new();
        flatten("", &v, &mut fields);
        let entry = topics.entry(msg.channel.topic.clone()).or_default();
        entry.0.push(msg.log_time as f64 * 1e-9);
        entry.1.push(fields);
    }
    let mut out = BTreeMap::new();
    for (topic, (times, messages)) in topics {
        let mut keys: Vec<String> = Vec::new();
        for m in &messages {
            for (k, _) in m {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        let mut cols = vec![("log_time".to_owned(), Column::Scalars(times))];
        for k in keys {
            let cells: Vec<Option<Leaf>> = messages
                .iter()
                .map(|m| m.iter().find(|(key, _)| *key == k).map(|(_, l)| l.clone()))
                .collect();
            let name = if k.is_empty() { "value".to_owned() } else { k };
            cols.push((name, column(&cells)));
        }
        out.insert(topic, cols);
    }
    Ok(out)
}
