//! Parquet rows in slices.
//!
//! The metadata (read once) gives the number of rows. Each slice is read with polars' row
//! offset and limit, which decodes only the pages holding those rows, so memory is bounded by
//! the slice and a page, not by the row group or the file.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use polars::prelude::*;

use super::guarded;
use super::parquet_footer::{check_metadata, metadata_len};
use super::parquet_pages::check_pages;
use crate::error::{Error, Result};

/// The rows of a Parquet file.
pub(super) struct ParquetRows {
    file: PathBuf,
    src: File,
    metadata: FileMetadataRef,
    n_rows: usize,
    next: usize,
}

impl ParquetRows {
    /// Opens the file, checks its footer ([`super::parquet_footer`]) and its page headers
    /// ([`super::parquet_pages`]), and reads its metadata.
    pub(super) fn open(path: &Path) -> Result<ParquetRows> {
        let io = |source| Error::Io {
            file: path.to_path_buf(),
            source,
        };
        let mut src = File::open(path).map_err(io)?;
        check_footer(&mut src).map_err(|e| match e {
            FooterError::Io(source) => io(source),
            FooterError::Malformed(message) => Error::Table {
                file: path.to_path_buf(),
                message: format!("malformed Parquet footer: {message}"),
            },
            FooterError::Pages(message) => Error::Table {
                file: path.to_path_buf(),
                message: format!("malformed Parquet page: {message}"),
            },
        })?;
        let (metadata, schema) = guarded(path, || {
            let mut reader = ParquetReader::new(&mut src);
            let metadata = reader.get_metadata().map(std::sync::Arc::clone)?;
            Ok((metadata, reader.schema()?))
        })?;
        // Every column must be numeric (docs/formats/recordings.md), whether the manifest uses
        // it or not; said here by name, before polars is asked to decode a type it has not
        // been built for.
        if let Some((name, field)) = schema.iter().find(|(_, f)| !numeric(&f.dtype)) {
            return Err(Error::NonNumericColumn {
                file: path.to_path_buf(),
                column: name.to_string(),
                dtype: type_name(&field.dtype),
            });
        }
        Ok(ParquetRows {
            file: path.to_path_buf(),
            src,
            n_rows: metadata.num_rows,
            metadata,
            next: 0,
        })
    }

    pub(super) fn n_rows(&self) -> usize {
        self.n_rows
    }

    /// `len` rows from row `offset`, of the given columns (all when `None`).
    fn read(
        &mut self,
        offset: usize,
        len: usize,
        columns: Option<Vec<String>>,
    ) -> Result<DataFrame> {
        guarded(&self.file, || {
            let mut reader = ParquetReader::new(&mut self.src)
                .with_slice(Some((offset, len)))
                .with_columns(columns);
            reader.set_metadata(self.metadata.clone());
            reader.finish()
        })
    }

    /// The next at most `max` rows; `None` after the last.
    pub(super) fn next_frame(&mut self, max: usize) -> Result<Option<DataFrame>> {
        if self.next >= self.n_rows {
            return Ok(None);
        }
        let len = max.min(self.n_rows - self.next);
        let df = self.read(self.next, len, None)?;
        self.next += len;
        Ok(Some(df))
    }

    /// The last row of one column.
    pub(super) fn last_row(&mut self, column: &str) -> Result<DataFrame> {
        self.read(
            self.n_rows.saturating_sub(1),
            1,
            Some(vec![column.to_string()]),
        )
    }
}

/// Whether a Parquet column of this Arrow type reads as numbers.
fn numeric(dtype: &ArrowDataType) -> bool {
    use ArrowDataType as A;
    matches!(
        dtype,
        A::Null
            | A::Int8
            | A::Int16
            | A::Int32
            | A::Int64
            | A::UInt8
            | A::UInt16
            | A::UInt32
            | A::UInt64
            | A::Float32
            | A::Float64
    )
}

/// A column type's name in an error, in the words polars uses for CSV columns.
fn type_name(dtype: &ArrowDataType) -> String {
    use ArrowDataType as A;
    match dtype {
        A::Boolean => "bool".into(),
        A::Utf8 | A::LargeUtf8 | A::Utf8View => "str".into(),
        A::Binary | A::LargeBinary | A::BinaryView | A::FixedSizeBinary(_) => "binary".into(),
        A::Date32 | A::Date64 => "date".into(),
        A::Time32(_) | A::Time64(_) => "time".into(),
        A::Timestamp(..) => "datetime".into(),
        A::Duration(_) => "duration".into(),
        A::Decimal(..) | A::Decimal32(..) | A::Decimal64(..) | A::Decimal256(..) => {
            "decimal".into()
        }
        A::List(_) | A::LargeList(_) | A::FixedSizeList(..) => "list".into(),
        A::Struct(_) => "struct".into(),
        other => format!("{other:?}").to_lowercase(),
    }
}

enum FooterError {
    Io(std::io::Error),
    Malformed(String),
    Pages(String),
}

/// Reads the footer of `src` and checks it (the metadata's stated length against the file, every
/// count inside against the metadata's bytes), then the page headers of every column chunk it
/// lists; the file is left positioned anywhere.
fn check_footer(src: &mut File) -> std::result::Result<(), FooterError> {
    let file_len = src.metadata().map_err(FooterError::Io)?.len();
    if file_len < 12 {
        return Err(FooterError::Malformed(format!(
            "{file_len} bytes: shorter than the magic, a footer and its length"
        )));
    }
    let mut tail = [0u8; 8];
    src.seek(SeekFrom::End(-8)).map_err(FooterError::Io)?;
    src.read_exact(&mut tail).map_err(FooterError::Io)?;
    let len = metadata_len(&tail, file_len).map_err(FooterError::Malformed)?;
    // `len` was checked against the file's size and a limit: this allocation is bounded.
    let mut metadata = vec![0u8; len];
    src.seek(SeekFrom::End(-8 - len as i64))
        .map_err(FooterError::Io)?;
    src.read_exact(&mut metadata).map_err(FooterError::Io)?;
    let footer = check_metadata(&metadata).map_err(FooterError::Malformed)?;
    let data_end = file_len - 8 - len as u64;
    check_pages(src, &footer, data_end).map_err(FooterError::Pages)
}
