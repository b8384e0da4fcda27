use crate::Error;

/// One output format: a file name and the bytes that go in it.
///
/// Exporters hold references to the result structs they render; they compute nothing. They are
/// `Sync` because [`crate::OutputDir`] renders them side by side.
pub trait Exporter: Sync {
    /// The file name inside the output directory, e.g. `summary.json`.
    fn file_name(&self) -> &str;
    /// The complete file contents.
    fn serialize(&self) -> Result<Vec<u8>, Error>;
}
