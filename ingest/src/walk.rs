//! A validating walker over a parsed TOML table that names the file and key path in every error.

use std::path::{Path, PathBuf};

use toml::{Table, Value};

use crate::error::{Error, Result};
use crate::suggest::closest;

/// A closed set of names in the manifest: an enum whose names are declared once, by `strum`,
/// in the crate that defines it.
pub(crate) trait Choice: Sized + std::str::FromStr + strum::VariantNames {}

impl<T: Sized + std::str::FromStr + strum::VariantNames> Choice for T {}

/// A numeric range rule.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Rule {
    /// Any finite number.
    Finite,
    /// Finite and > 0.
    Positive,
    /// Finite and >= 0.
    NonNegative,
    /// Finite, `lo <= x < hi`.
    HalfOpen(f64, f64),
    /// Finite, `lo < x <= hi`.
    OpenClosed(f64, f64),
}

impl Rule {
    fn accepts(self, x: f64) -> bool {
        x.is_finite()
            && match self {
                Rule::Finite => true,
                Rule::Positive => x > 0.0,
                Rule::NonNegative => x >= 0.0,
                Rule::HalfOpen(lo, hi) => lo <= x && x < hi,
                Rule::OpenClosed(lo, hi) => lo < x && x <= hi,
            }
    }
    fn describe(self) -> String {
        match self {
            Rule::Finite => "a finite number".into(),
            Rule::Positive => "a positive number".into(),
            Rule::NonNegative => "a number >= 0".into(),
            Rule::HalfOpen(lo, hi) => format!("a number in [{lo}, {hi})"),
            Rule::OpenClosed(lo, hi) => format!("a number in ({lo}, {hi}]"),
        }
    }
}

/// A short description of a TOML value for error messages.
pub(crate) fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("{s:?}"),
        Value::Integer(i) => i.to_string(),
        Value::Float(x) => x.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::Datetime(d) => format!("the date-time {d}"),
        Value::Array(a) => format!("an array of {} items", a.len()),
        Value::Table(_) => "a table".into(),
    }
}

/// One table of the manifest and its path.
#[derive(Clone, Copy)]
pub(crate) struct Tbl<'a> {
    pub file: &'a Path,
    pub table: &'a Table,
    pub path: &'a str,
}

/// An owned path string paired with a table, for child tables.
pub(crate) struct OwnedTbl<'a> {
    pub file: &'a Path,
    pub table: &'a Table,
    pub path: String,
}

impl<'a> OwnedTbl<'a> {
    pub fn view(&self) -> Tbl<'_> {
        Tbl {
            file: self.file,
            table: self.table,
            path: &self.path,
        }
    }
}

impl<'a> Tbl<'a> {
    pub fn key_path(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    fn file_buf(&self) -> PathBuf {
        self.file.to_path_buf()
    }

    /// An [`Error::InvalidValue`] for `key`.
    pub fn invalid(&self, key: &str, expected: impl Into<String>, got: impl Into<String>) -> Error {
        Error::InvalidValue {
            file: self.file_buf(),
            path: self.key_path(key),
            expected: expected.into(),
            got: got.into(),
        }
    }

    /// An [`Error::MissingKey`] for `key`.
    pub fn missing(&self, key: &str, hint: Option<String>) -> Error {
        Error::MissingKey {
            file: self.file_buf(),
            path: self.key_path(key),
            hint,
        }
    }

    /// Errors on the first key not in `valid`.
    pub fn check_keys(&self, valid: &[&str]) -> Result<()> {
        for key in self.table.keys() {
            if !valid.contains(&key.as_str()) {
                return Err(Error::UnknownKey {
                    file: self.file_buf(),
                    table: self.path.to_string(),
                    key: key.clone(),
                    valid: valid.iter().map(|s| s.to_string()).collect(),
                    suggestion: closest(key, valid.iter().copied()),
                });
            }
        }
        Ok(())
    }

    pub fn has(&self, key: &str) -> bool {
        self.table.contains_key(key)
    }

    pub fn opt_str(&self, key: &str) -> Result<Option<String>> {
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.invalid(key, "a string", describe(v))),
        }
    }

    pub fn req_str(&self, key: &str) -> Result<String> {
        self.opt_str(key)?.ok_or_else(|| self.missing(key, None))
    }

    /// A non-empty name.
    pub fn req_name(&self, key: &str) -> Result<String> {
        let s = self.req_str(key)?;
        if s.trim().is_empty() {
            return Err(self.invalid(key, "a non-empty name", "\"\""));
        }
        Ok(s)
    }

    pub fn opt_f64(&self, key: &str, rule: Rule) -> Result<Option<f64>> {
        let x = match self.table.get(key) {
            None => return Ok(None),
            Some(Value::Float(x)) => *x,
            Some(Value::Integer(i)) => *i as f64,
            Some(v) => return Err(self.invalid(key, rule.describe(), describe(v))),
        };
        if !rule.accepts(x) {
            return Err(self.invalid(key, rule.describe(), x.to_string()));
        }
        Ok(Some(x))
    }

    pub fn req_f64(&self, key: &str, rule: Rule) -> Result<f64> {
        self.opt_f64(key, rule)?
            .ok_or_else(|| self.missing(key, None))
    }

    /// An integer `>= min`.
    pub fn opt_int(&self, key: &str, min: i64) -> Result<Option<i64>> {
        let expected = || format!("an integer >= {min}");
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::Integer(i)) if *i >= min => Ok(Some(*i)),
            Some(v) => Err(self.invalid(key, expected(), describe(v))),
        }
    }

    pub fn opt_bool(&self, key: &str) -> Result<Option<bool>> {
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::Boolean(b)) => Ok(Some(*b)),
            Some(v) => Err(self.invalid(key, "true or false", describe(v))),
        }
    }

    pub fn opt_choice<E: Choice>(&self, key: &str) -> Result<Option<E>> {
        let names = || {
            E::VARIANTS
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect::<Vec<_>>()
                .join(" | ")
        };
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => match s.parse::<E>() {
                Ok(e) => Ok(Some(e)),
                Err(_) => {
                    let hint = closest(s, E::VARIANTS.iter().copied())
                        .map(|c| format!(" (did you mean `{c}`?)"))
                        .unwrap_or_default();
                    Err(self.invalid(key, format!("one of {}", names()), format!("{s:?}{hint}")))
                }
            },
            Some(v) => Err(self.invalid(key, format!("one of {}", names()), describe(v))),
        }
    }

    pub fn req_choice<E: Choice>(&self, key: &str) -> Result<E> {
        self.opt_choice(key)?.ok_or_else(|| self.missing(key, None))
    }

    pub fn opt_table(&self, key: &str) -> Result<Option<OwnedTbl<'a>>> {
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::Table(t)) => Ok(Some(OwnedTbl {
                file: self.file,
                table: t,
                path: self.key_path(key),
            })),
            Some(v) => Err(self.invalid(key, "a table", describe(v))),
        }
    }

    /// An array of tables (`[[key]]`), each with path `key[i]`; absent means empty.
    pub fn array_of_tables(&self, key: &str) -> Result<Vec<OwnedTbl<'a>>> {
        match self.table.get(key) {
            None => Ok(Vec::new()),
            Some(Value::Array(items)) => items
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Table(t) => Ok(OwnedTbl {
                        file: self.file,
                        table: t,
                        path: format!("{}[{i}]", self.key_path(key)),
                    }),
                    other => Err(Error::InvalidValue {
                        file: self.file_buf(),
                        path: format!("{}[{i}]", self.key_path(key)),
                        expected: "a table".into(),
                        got: describe(other),
                    }),
                })
                .collect(),
            Some(v) => {
                Err(self.invalid(key, format!("an array of tables ([[{key}]])"), describe(v)))
            }
        }
    }

    /// An array of finite numbers (integers accepted).
    pub fn opt_f64_array(&self, key: &str, rule: Rule) -> Result<Option<Vec<f64>>> {
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::Array(items)) => {
                let path = self.key_path(key);
                items
                    .iter()
                    .enumerate()
                    .map(|(i, v)| number_at(self.file, &format!("{path}[{i}]"), v, rule))
                    .collect::<Result<Vec<_>>>()
                    .map(Some)
            }
            Some(v) => Err(self.invalid(key, "an array of numbers", describe(v))),
        }
    }

    /// `[lo, hi]` with `0 <= lo < hi`.
    pub fn opt_band(&self, key: &str) -> Result<Option<[f64; 2]>> {
        let Some(v) = self.opt_f64_array(key, Rule::NonNegative)? else {
            return Ok(None);
        };
        match v.as_slice() {
            [lo, hi] if lo < hi => Ok(Some([*lo, *hi])),
            [lo, hi] => {
                Err(self.invalid(key, "[lo, hi] with 0 <= lo < hi", format!("[{lo}, {hi}]")))
            }
            other => Err(self.invalid(
                key,
                "[lo, hi] with 0 <= lo < hi",
                format!("an array of {} numbers", other.len()),
            )),
        }
    }

    /// An array of `[a, b]` pairs of numbers `a` ≥ 0 and `b` > 0 (`[[f_hz, value], ...]`).
    pub fn opt_pairs(&self, key: &str) -> Result<Option<Vec<[f64; 2]>>> {
        Ok(self
            .opt_rows(
                key,
                &[Rule::NonNegative, Rule::Positive],
                "a pair [frequency_hz, value]",
            )?
            .map(|rows| rows.into_iter().map(|r| [r[0], r[1]]).collect()))
    }

    /// An array of rows of numbers, row i's number j under `rules[j]` (every row as long as
    /// `rules`); `what` describes a row in errors (`a pair [frequency_hz, value]`).
    pub fn opt_rows(&self, key: &str, rules: &[Rule], what: &str) -> Result<Option<Vec<Vec<f64>>>> {
        let path = self.key_path(key);
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::Array(items)) => items
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Array(row) if row.len() == rules.len() => row
                        .iter()
                        .zip(rules)
                        .enumerate()
                        .map(|(j, (x, &rule))| {
                            number_at(self.file, &format!("{path}[{i}][{j}]"), x, rule)
                        })
                        .collect(),
                    other => Err(Error::InvalidValue {
                        file: self.file_buf(),
                        path: format!("{path}[{i}]"),
                        expected: what.into(),
                        got: describe(other),
                    }),
                })
                .collect::<Result<Vec<_>>>()
                .map(Some),
            Some(v) => Err(self.invalid(key, format!("an array, each {what}"), describe(v))),
        }
    }

    /// An array of strings.
    pub fn opt_str_array(&self, key: &str) -> Result<Option<Vec<String>>> {
        match self.table.get(key) {
            None => Ok(None),
            Some(Value::Array(items)) => items
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::String(s) => Ok(s.clone()),
                    other => Err(Error::InvalidValue {
                        file: self.file_buf(),
                        path: format!("{}[{i}]", self.key_path(key)),
                        expected: "a string".into(),
                        got: describe(other),
                    }),
                })
                .collect::<Result<Vec<_>>>()
                .map(Some),
            Some(v) => Err(self.invalid(key, "an array of strings", describe(v))),
        }
    }

    /// An `n × n` matrix of finite numbers.
    pub fn opt_matrix(&self, key: &str, n: usize) -> Result<Option<Vec<Vec<f64>>>> {
        let path = self.key_path(key);
        let rows = match self.table.get(key) {
            None => return Ok(None),
            Some(Value::Array(rows)) => rows,
            Some(v) => {
                return Err(self.invalid(key, format!("a {n}×{n} array of arrays"), describe(v)));
            }
        };
        if rows.len() != n {
            return Err(self.invalid(
                key,
                format!("{n} rows (one per dof)"),
                format!("{} rows", rows.len()),
            ));
        }
        let mut out = Vec::with_capacity(n);
        for (i, row) in rows.iter().enumerate() {
            let row_path = format!("{path}[{i}]");
            let Value::Array(cells) = row else {
                return Err(Error::InvalidValue {
                    file: self.file_buf(),
                    path: row_path,
                    expected: format!("a row of {n} numbers"),
                    got: describe(row),
                });
            };
            if cells.len() != n {
                return Err(Error::InvalidValue {
                    file: self.file_buf(),
                    path: row_path,
                    expected: format!("a row of {n} numbers (one per dof)"),
                    got: format!("{} numbers", cells.len()),
                });
            }
            out.push(
                cells
                    .iter()
                    .enumerate()
                    .map(|(j, c)| {
                        number_at(self.file, &format!("{row_path}[{j}]"), c, Rule::Finite)
                    })
                    .collect::<Result<Vec<_>>>()?,
            );
        }
        Ok(Some(out))
    }
}

fn number_at(file: &Path, path: &str, v: &Value, rule: Rule) -> Result<f64> {
    let x = match v {
        Value::Float(x) => *x,
        Value::Integer(i) => *i as f64,
        other => {
            return Err(Error::InvalidValue {
                file: file.to_path_buf(),
                path: path.to_string(),
                expected: rule.describe(),
                got: describe(other),
            });
        }
    };
    if !rule.accepts(x) {
        return Err(Error::InvalidValue {
            file: file.to_path_buf(),
            path: path.to_string(),
            expected: rule.describe(),
            got: x.to_string(),
        });
    }
    Ok(x)
}
