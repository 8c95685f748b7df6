//! A kit for fuzzing text files with proptest: a seeded configuration,
//! the byte ranges of the numbers in a text, and random edits of a valid
//! file (a number replaced by a special spelling or another value, lines
//! deleted, duplicated or swapped, a byte flipped, the text cut, junk
//! inserted).
//!
//! What differs between formats is a parameter of [`TextEdits`]: the
//! special spellings, which numbers may be edited, the edits' weights and
//! the replacement values. Edits that belong to one format (e.g. a URDF's
//! elements) stay in its test, next to [`splice`] and [`pick`].

use proptest::prelude::*;
use proptest::strategy::{BoxedStrategy, Union};
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

/// A reproducible proptest configuration: `cases` cases from a ChaCha RNG
/// seeded with `seed`, no failure persistence files.
#[must_use]
pub fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Byte ranges of the numbers in `text` (a digit, or a minus before a
/// digit, then digits, `.`, `e`, `E`, `-`, `+`) that begin the text or
/// follow a byte for which `after` holds.
pub fn numbers(text: &str, after: impl Fn(u8) -> bool) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts =
            b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || after(b[i - 1])) {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'-' | b'+'))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

/// The ranges of `ranges` (sorted, as [`numbers`] returns them) that lie
/// inside double quotes, e.g. XML attribute values.
#[must_use]
pub fn quoted(text: &str, ranges: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut quotes = 0usize;
    let mut at = 0;
    ranges
        .into_iter()
        .filter(|&(s, _)| {
            quotes += b[at..s].iter().filter(|&&c| c == b'"').count();
            at = s;
            quotes % 2 == 1
        })
        .collect()
}

/// `text` with the bytes `a..b` replaced by `with`.
#[must_use]
pub fn splice(text: &str, (a, b): (usize, usize), with: &str) -> String {
    format!("{}{with}{}", &text[..a], &text[b..])
}

/// The `k`-th element of `v`, modulo its length; `None` if it is empty.
#[must_use]
pub fn pick<T: Copy>(v: &[T], k: usize) -> Option<T> {
    (!v.is_empty()).then(|| v[k % v.len()])
}

/// One edit of a text file (indices are taken modulo what there is).
#[derive(Debug, Clone)]
pub enum Edit {
    /// Replace the `k`-th number with the `s`-th special spelling.
    Number(usize, usize),
    /// Replace the `k`-th number with another finite number.
    Value(usize, f64),
    /// Delete line `k`.
    DeleteLine(usize),
    /// Duplicate line `k`.
    DuplicateLine(usize),
    /// Swap lines `a` and `b`.
    SwapLines(usize, usize),
    /// Set the byte at `k` (the text is dropped if that breaks its UTF-8).
    Byte(usize, u8),
    /// Cut the text at `k`.
    Truncate(usize),
    /// Insert junk at `k`.
    Insert(usize, String),
}

/// The edits of one file format.
#[derive(Debug, Clone, Copy)]
pub struct TextEdits {
    /// What a number may be replaced with ([`Edit::Number`]): non-finite and
    /// overflowing spellings, extremes, other types.
    pub special: &'static [&'static str],
    /// The numbers that [`Edit::Number`] and [`Edit::Value`] may replace.
    pub numbers: fn(&str) -> Vec<(usize, usize)>,
    /// The weights of the edits, in the order of [`Edit`]'s variants;
    /// 0 leaves an edit out.
    pub weights: [u32; 8],
    /// The replacement values of [`Edit::Value`].
    pub values: fn() -> BoxedStrategy<f64>,
}

impl TextEdits {
    /// One random edit.
    pub fn edit(&self) -> BoxedStrategy<Edit> {
        let [
            number,
            value,
            delete,
            duplicate,
            swap,
            byte,
            truncate,
            insert,
        ] = self.weights;
        let arms: [(u32, BoxedStrategy<Edit>); 8] = [
            (
                number,
                (any::<usize>(), 0..self.special.len())
                    .prop_map(|(k, s)| Edit::Number(k, s))
                    .boxed(),
            ),
            (
                value,
                (any::<usize>(), (self.values)())
                    .prop_map(|(k, v)| Edit::Value(k, v))
                    .boxed(),
            ),
            (delete, any::<usize>().prop_map(Edit::DeleteLine).boxed()),
            (
                duplicate,
                any::<usize>().prop_map(Edit::DuplicateLine).boxed(),
            ),
            (
                swap,
                (any::<usize>(), any::<usize>())
                    .prop_map(|(a, b)| Edit::SwapLines(a, b))
                    .boxed(),
            ),
            (
                byte,
                (any::<usize>(), 0x20u8..0x7f)
                    .prop_map(|(k, b)| Edit::Byte(k, b))
                    .boxed(),
            ),
            (truncate, any::<usize>().prop_map(Edit::Truncate).boxed()),
            (
                insert,
                (any::<usize>(), "[ -~]{0,12}")
                    .prop_map(|(k, s)| Edit::Insert(k, s))
                    .boxed(),
            ),
        ];
        Union::new_weighted(arms.into_iter().filter(|(w, _)| *w > 0).collect()).boxed()
    }

    /// One to three random edits.
    pub fn edits(&self) -> BoxedStrategy<Vec<Edit>> {
        prop::collection::vec(self.edit(), 1..4).boxed()
    }

    /// `text` after the edit `e` (unchanged if the edit finds nothing to
    /// change).
    #[must_use]
    pub fn apply(&self, text: &str, e: &Edit) -> String {
        let lines: Vec<&str> = text.lines().collect();
        let nl = lines.len().max(1);
        let char_boundary = |k: usize| {
            let mut k = k % (text.len() + 1);
            while !text.is_char_boundary(k) {
                k -= 1;
            }
            k
        };
        match e {
            Edit::Number(k, s) => match pick(&(self.numbers)(text), *k) {
                Some(r) => splice(text, r, self.special[*s]),
                None => text.to_string(),
            },
            Edit::Value(k, v) => match pick(&(self.numbers)(text), *k) {
                Some(r) => splice(text, r, &format!("{v:?}")),
                None => text.to_string(),
            },
            Edit::DeleteLine(k) if !lines.is_empty() => {
                let mut l = lines.clone();
                l.remove(k % nl);
                l.join("\n")
            }
            Edit::DuplicateLine(k) if !lines.is_empty() => {
                let mut l = lines.clone();
                l.insert(k % nl, lines[k % nl]);
                l.join("\n")
            }
            Edit::SwapLines(a, b) if !lines.is_empty() => {
                let mut l = lines.clone();
                l.swap(a % nl, b % nl);
                l.join("\n")
            }
            Edit::Byte(k, b) if !text.is_empty() => {
                let mut bytes = text.as_bytes().to_vec();
                let k = k % bytes.len();
                bytes[k] = *b;
                String::from_utf8(bytes).unwrap_or_default()
            }
            Edit::Truncate(k) => text[..char_boundary(*k)].to_string(),
            Edit::Insert(k, s) => splice(text, (char_boundary(*k), char_boundary(*k)), s),
            _ => text.to_string(),
        }
    }
}
