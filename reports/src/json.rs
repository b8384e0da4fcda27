use serde::Serialize;

use crate::{Error, Exporter};

/// Any serialisable result written as pretty-printed JSON (with a trailing newline).
///
/// Used for `summary.json`, `frf-summary.json` and other JSON outputs. Serialisation follows the
/// struct's field order, so equal results give byte-identical files.
pub struct JsonFile<'a, T: Serialize> {
    name: &'a str,
    value: &'a T,
}

impl<'a, T: Serialize> JsonFile<'a, T> {
    /// A JSON file named `name` holding `value`.
    pub fn new(name: &'a str, value: &'a T) -> Self {
        JsonFile { name, value }
    }
}

impl<T: Serialize + Sync> Exporter for JsonFile<'_, T> {
    fn file_name(&self) -> &str {
        self.name
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        let mut bytes = serde_json::to_vec_pretty(self.value).map_err(|e| Error::Serialize {
            file: self.name.to_string(),
            message: e.to_string(),
        })?;
        bytes.push(b'\n');
        Ok(bytes)
    }
}
