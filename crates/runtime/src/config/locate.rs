//! Where in a TOML text a key is: the dotted key and the line of an error,
//! so that every configuration error names both.

use super::ConfigFileError;

/// Turns a toml error into a key-naming error.
pub(super) fn de_error(src: &str, e: &toml::de::Error) -> ConfigFileError {
    let msg = e.message().trim().to_string();
    let (key, line) = match e.span() {
        Some(span) => {
            let (mut key, line) = key_at(src, span.start);
            // "missing field `x`" points at the table; "unknown field `x`" at the key.
            if let Some(f) = backticked(&msg, "missing field `") {
                key = join(&key, &f);
            } else if let Some(f) = backticked(&msg, "unknown field `")
                && !key.ends_with(&f)
            {
                key = join(&key, &f);
            }
            (key, Some(line))
        }
        None => (
            backticked(&msg, "missing field `").unwrap_or_default(),
            None,
        ),
    };
    ConfigFileError::Invalid {
        key,
        line,
        reason: msg,
    }
}

pub(super) fn join(a: &str, b: &str) -> String {
    if a.is_empty() {
        b.to_string()
    } else {
        format!("{a}.{b}")
    }
}

pub(super) fn backticked(msg: &str, after: &str) -> Option<String> {
    let i = msg.find(after)? + after.len();
    let rest = &msg[i..];
    Some(rest[..rest.find('`')?].to_string())
}

/// The header of a `[table]` or `[[array]]` line.
pub(super) fn header(line: &str) -> Option<String> {
    let t = line.trim();
    let t = t.split('#').next().unwrap_or("").trim();
    let inner = t
        .strip_prefix("[[")
        .and_then(|s| s.strip_suffix("]]"))
        .or_else(|| t.strip_prefix('[').and_then(|s| s.strip_suffix(']')))?;
    Some(
        inner
            .split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect::<Vec<_>>()
            .join("."),
    )
}

/// The key of a `key = value` line (dotted keys kept).
pub(super) fn line_key(line: &str) -> Option<String> {
    let t = line.trim_start();
    if t.starts_with('#') || t.starts_with('[') {
        return None;
    }
    let (k, _) = t.split_once('=')?;
    let k = k.trim();
    if k.is_empty() || k.contains(' ') && !k.contains('"') {
        return None;
    }
    Some(
        k.split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect::<Vec<_>>()
            .join("."),
    )
}

/// The dotted key at byte `offset` of `src`, and its 1-based line.
pub(super) fn key_at(src: &str, offset: usize) -> (String, usize) {
    let mut table = String::new();
    let mut last_key: Option<String> = None;
    let mut pos = 0;
    for (i, line) in src.split_inclusive('\n').enumerate() {
        let end = pos + line.len();
        if let Some(h) = header(line) {
            table = h;
            last_key = None;
        } else if let Some(k) = line_key(line) {
            last_key = Some(k);
        }
        if offset < end || end == src.len() {
            let key = match (header(line), line_key(line)) {
                (Some(h), _) => h,
                (None, Some(k)) => join(&table, &k),
                // Inside a multi-line value: the key it belongs to.
                (None, None) => last_key
                    .as_deref()
                    .map(|k| join(&table, k))
                    .unwrap_or(table),
            };
            return (key, i + 1);
        }
        pos = end;
    }
    (table, src.lines().count().max(1))
}

/// The 1-based line where the dotted `key` (array indices and the part
/// below a scalar dropped) is defined, if it can be found.
pub(super) fn line_of_key(src: &str, key: &str) -> Option<usize> {
    let key = key.split('[').next().unwrap_or(key);
    let mut table = String::new();
    let mut table_line = None;
    let mut best = None;
    for (i, line) in src.lines().enumerate() {
        if let Some(h) = header(line) {
            table = h;
            if table == key {
                table_line = Some(i + 1);
            }
        } else if let Some(k) = line_key(line) {
            let full = join(&table, &k);
            if full == key {
                return Some(i + 1);
            }
            // `controller.adaptation` names a table whose error is about one of its keys.
            if key.starts_with(&format!("{full}.")) {
                best = Some(i + 1);
            }
        }
    }
    best.or(table_line)
}

pub(super) fn find_non_finite(t: &toml::Table, path: &mut String) -> Option<(String, f64)> {
    for (k, v) in t {
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(k);
        if let Some(hit) = non_finite_value(v, path) {
            return Some(hit);
        }
        path.truncate(len);
    }
    None
}

pub(super) fn non_finite_value(v: &toml::Value, path: &mut String) -> Option<(String, f64)> {
    match v {
        toml::Value::Float(f) if !f.is_finite() => Some((path.clone(), *f)),
        toml::Value::Table(t) => find_non_finite(t, path),
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                if let Some(hit) = non_finite_value(x, path) {
                    return Some(hit);
                }
                path.truncate(len);
            }
            None
        }
        _ => None,
    }
}

/// The first array of `given` (the file as written) whose length differs
/// from the same key's array in `parsed` (the file as the configuration
/// read it, serialised again): serde fills a fixed-size array from the
/// first entries of a longer one and ignores the rest, so a `stiffness` of
/// 7 entries would pass unnoticed. Returns the key, the given and the
/// expected length.
pub(super) fn find_length_mismatch(
    given: &toml::Table,
    parsed: &toml::Table,
    path: &mut String,
) -> Option<(String, usize, usize)> {
    for (k, v) in given {
        let Some(p) = parsed.get(k) else { continue };
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(k);
        let hit = match (v, p) {
            (toml::Value::Table(a), toml::Value::Table(b)) => find_length_mismatch(a, b, path),
            (toml::Value::Array(a), toml::Value::Array(b)) if a.len() != b.len() => {
                Some((path.clone(), a.len(), b.len()))
            }
            _ => None,
        };
        if hit.is_some() {
            return hit;
        }
        path.truncate(len);
    }
    None
}
