//! The Parquet footer checked before polars reads it: every field the reader decodes has the
//! type the format gives it, and every length and count fits in the bytes that hold it.
//!
//! A Parquet file ends with its metadata (a Thrift compact-protocol struct, `FileMetaData` of
//! the format's `parquet.thrift`), the metadata's length (`u32`, little-endian) and the magic
//! `PAR1`. Polars' metadata decoder sizes its vectors by the list counts it reads there, so
//! one corrupted count asks for gigabytes, and an allocation that fails aborts the process.
//! It also decodes a field by its id, not by the type the bytes announce: a field whose type
//! byte was corrupted is read as the list (or string) its id calls for, from bytes that are
//! not one.
//!
//! The metadata is walked ([`super::parquet_thrift`]) with the shapes below, the fields that
//! decoder reads (from the format's definitions). The walk also refuses a schema that nests
//! deeper than [`MAX_SCHEMA_DEPTH`] (the decoder follows `SchemaElement.num_children` by
//! recursion) and records where each column chunk lies, for the page check
//! ([`super::parquet_pages`]). What passes cannot make the decoder allocate more than a small
//! multiple of the footer's bytes, nor recurse without bound.

use super::parquet_thrift::{Record, Shape, Ty, Walk};

/// The footer's magic.
const MAGIC: &[u8; 4] = b"PAR1";

/// Columns nested deeper than this are refused (the tables `ingest` reads are flat: a root
/// and its columns).
const MAX_SCHEMA_DEPTH: usize = 32;

/// The longest metadata accepted, bytes (a footer is kilobytes to a few megabytes).
pub(super) const MAX_METADATA_BYTES: usize = 256 << 20;

/// The metadata's length stated at the end of a file of `file_len` bytes whose last 8 bytes
/// are `tail`, when it fits in the file.
pub(super) fn metadata_len(tail: &[u8; 8], file_len: u64) -> Result<usize, String> {
    if &tail[4..] != MAGIC {
        return Err("no PAR1 magic at the end: not a Parquet file, or a truncated one".into());
    }
    let len = u32::from_le_bytes(tail[..4].try_into().expect("4 bytes"));
    let room = file_len.saturating_sub(12);
    if u64::from(len) > room || len as usize > MAX_METADATA_BYTES {
        return Err(format!(
            "the footer states {len} bytes of metadata; the file holds {room} before it"
        ));
    }
    Ok(len as usize)
}

/// Where a column chunk's pages lie, as its metadata says (unchecked values).
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct ChunkFacts {
    /// `ColumnMetaData.num_values`.
    pub num_values: Option<i64>,
    /// `ColumnMetaData.total_compressed_size`: the bytes of its pages, headers included.
    pub total_compressed_size: Option<i64>,
    /// `ColumnMetaData.data_page_offset`.
    pub data_page_offset: Option<i64>,
    /// `ColumnMetaData.dictionary_page_offset`.
    pub dictionary_page_offset: Option<i64>,
}

/// What the footer check found: the column chunks of every row group.
#[derive(Debug, Default)]
pub(super) struct Footer {
    /// `num_children` of every schema element walked (0 when absent).
    schema_children: Vec<i32>,
    /// Per row group, its column chunks.
    pub row_groups: Vec<Vec<ChunkFacts>>,
}

impl Record for Footer {
    fn start(&mut self, shape: &Shape) {
        match shape.name {
            "SchemaElement" => self.schema_children.push(0),
            "RowGroup" => self.row_groups.push(Vec::new()),
            "ColumnChunk" => {
                if let Some(g) = self.row_groups.last_mut() {
                    g.push(ChunkFacts::default());
                }
            }
            _ => {}
        }
    }

    fn int(&mut self, shape: &Shape, id: i16, value: i64) -> Result<(), String> {
        match (shape.name, id) {
            ("SchemaElement", NUM_CHILDREN) => {
                let n = i32::try_from(value)
                    .map_err(|_| format!("a num_children of {value} in the schema"))?;
                *self.schema_children.last_mut().expect("started") = n;
            }
            ("ColumnMetaData", _) => {
                if let Some(c) = self.row_groups.last_mut().and_then(|g| g.last_mut()) {
                    match id {
                        5 => c.num_values = Some(value),
                        7 => c.total_compressed_size = Some(value),
                        9 => c.data_page_offset = Some(value),
                        11 => c.dictionary_page_offset = Some(value),
                        _ => {}
                    }
                }
            }
            _ => {}
        }
        Ok(())
    }
}

/// Checks the file metadata `bytes` (the footer's struct) as the module docs say.
pub(super) fn check_metadata(bytes: &[u8]) -> Result<Footer, String> {
    let mut w = Walk::new(bytes, Footer::default());
    w.known(Ty::Struct(&FILE_METADATA), 0)?;
    schema_depth(&w.record.schema_children)?;
    Ok(w.record)
}

/// `SchemaElement.num_children`'s field id (the walk records it, see [`schema_depth`]).
const NUM_CHILDREN: i16 = 5;

static FILE_METADATA: Shape = Shape {
    name: "FileMetaData",
    fields: &[
        (1, "version", Ty::I32),
        (2, "schema", Ty::List(&Ty::Struct(&SCHEMA_ELEMENT))),
        (3, "num_rows", Ty::I64),
        (4, "row_groups", Ty::List(&Ty::Struct(&ROW_GROUP))),
        (5, "key_value_metadata", Ty::List(&Ty::Struct(&KEY_VALUE))),
        (6, "created_by", Ty::Binary),
        (7, "column_orders", Ty::List(&Ty::Struct(&COLUMN_ORDER))),
    ],
};

static SCHEMA_ELEMENT: Shape = Shape {
    name: "SchemaElement",
    fields: &[
        (1, "type", Ty::I32),
        (2, "type_length", Ty::I32),
        (3, "repetition_type", Ty::I32),
        (4, "name", Ty::Binary),
        (NUM_CHILDREN, "num_children", Ty::I32),
        (6, "converted_type", Ty::I32),
        (7, "scale", Ty::I32),
        (8, "precision", Ty::I32),
        (9, "field_id", Ty::I32),
        (10, "logicalType", Ty::Struct(&LOGICAL_TYPE)),
    ],
};

/// A struct whose fields the decoder steps over (the empty members of unions).
pub(super) static EMPTY: Shape = Shape {
    name: "(empty struct)",
    fields: &[],
};

static LOGICAL_TYPE: Shape = Shape {
    name: "LogicalType",
    fields: &[
        (1, "STRING", Ty::Struct(&EMPTY)),
        (2, "MAP", Ty::Struct(&EMPTY)),
        (3, "LIST", Ty::Struct(&EMPTY)),
        (4, "ENUM", Ty::Struct(&EMPTY)),
        (5, "DECIMAL", Ty::Struct(&DECIMAL_TYPE)),
        (6, "DATE", Ty::Struct(&EMPTY)),
        (7, "TIME", Ty::Struct(&TIME_TYPE)),
        (8, "TIMESTAMP", Ty::Struct(&TIME_TYPE)),
        (10, "INTEGER", Ty::Struct(&INT_TYPE)),
        (11, "UNKNOWN", Ty::Struct(&EMPTY)),
        (12, "JSON", Ty::Struct(&EMPTY)),
        (13, "BSON", Ty::Struct(&EMPTY)),
        (14, "UUID", Ty::Struct(&EMPTY)),
        (15, "FLOAT16", Ty::Struct(&EMPTY)),
    ],
};

static DECIMAL_TYPE: Shape = Shape {
    name: "DecimalType",
    fields: &[(1, "scale", Ty::I32), (2, "precision", Ty::I32)],
};

/// `TimeType` and `TimestampType`, which have the same fields.
static TIME_TYPE: Shape = Shape {
    name: "TimeType",
    fields: &[
        (1, "isAdjustedToUTC", Ty::Bool),
        (2, "unit", Ty::Struct(&TIME_UNIT)),
    ],
};

static TIME_UNIT: Shape = Shape {
    name: "TimeUnit",
    fields: &[
        (1, "MILLIS", Ty::Struct(&EMPTY)),
        (2, "MICROS", Ty::Struct(&EMPTY)),
        (3, "NANOS", Ty::Struct(&EMPTY)),
    ],
};

static INT_TYPE: Shape = Shape {
    name: "IntType",
    fields: &[(1, "bitWidth", Ty::Byte), (2, "isSigned", Ty::Bool)],
};

static ROW_GROUP: Shape = Shape {
    name: "RowGroup",
    fields: &[
        (1, "columns", Ty::List(&Ty::Struct(&COLUMN_CHUNK))),
        (2, "total_byte_size", Ty::I64),
        (3, "num_rows", Ty::I64),
        (4, "sorting_columns", Ty::List(&Ty::Struct(&SORTING_COLUMN))),
        (5, "file_offset", Ty::I64),
        (6, "total_compressed_size", Ty::I64),
        (7, "ordinal", Ty::I16),
    ],
};

static COLUMN_CHUNK: Shape = Shape {
    name: "ColumnChunk",
    fields: &[
        (1, "file_path", Ty::Binary),
        (2, "file_offset", Ty::I64),
        (3, "meta_data", Ty::Struct(&COLUMN_META_DATA)),
        (4, "offset_index_offset", Ty::I64),
        (5, "offset_index_length", Ty::I32),
        (6, "column_index_offset", Ty::I64),
        (7, "column_index_length", Ty::I32),
    ],
};

static COLUMN_META_DATA: Shape = Shape {
    name: "ColumnMetaData",
    fields: &[
        (1, "type", Ty::I32),
        (2, "encodings", Ty::List(&Ty::I32)),
        (3, "path_in_schema", Ty::List(&Ty::Binary)),
        (4, "codec", Ty::I32),
        (5, "num_values", Ty::I64),
        (6, "total_uncompressed_size", Ty::I64),
        (7, "total_compressed_size", Ty::I64),
        (9, "data_page_offset", Ty::I64),
        (10, "index_page_offset", Ty::I64),
        (11, "dictionary_page_offset", Ty::I64),
        (12, "statistics", Ty::Struct(&STATISTICS)),
        (14, "bloom_filter_offset", Ty::I64),
        (15, "bloom_filter_length", Ty::I32),
    ],
};

pub(super) static STATISTICS: Shape = Shape {
    name: "Statistics",
    fields: &[
        (1, "max", Ty::Binary),
        (2, "min", Ty::Binary),
        (3, "null_count", Ty::I64),
        (4, "distinct_count", Ty::I64),
        (5, "max_value", Ty::Binary),
        (6, "min_value", Ty::Binary),
        (7, "is_max_value_exact", Ty::Bool),
        (8, "is_min_value_exact", Ty::Bool),
    ],
};

static KEY_VALUE: Shape = Shape {
    name: "KeyValue",
    fields: &[(1, "key", Ty::Binary), (2, "value", Ty::Binary)],
};

static SORTING_COLUMN: Shape = Shape {
    name: "SortingColumn",
    fields: &[
        (1, "column_idx", Ty::I32),
        (2, "descending", Ty::Bool),
        (3, "nulls_first", Ty::Bool),
    ],
};

static COLUMN_ORDER: Shape = Shape {
    name: "ColumnOrder",
    fields: &[
        (1, "TYPE_ORDER", Ty::Struct(&EMPTY)),
        (2, "IEEE_754_TOTAL_ORDER", Ty::Struct(&EMPTY)),
    ],
};

/// Refuses a schema whose elements (`num_children` of each, in the footer's pre-order) nest
/// deeper than [`MAX_SCHEMA_DEPTH`].
fn schema_depth(children: &[i32]) -> Result<(), String> {
    // The children still to come of each open element, outermost first.
    let mut open: Vec<i32> = Vec::new();
    for (i, &n) in children.iter().enumerate() {
        if let Some(left) = open.last_mut() {
            *left -= 1;
        }
        if n > 0 {
            open.push(n);
            if open.len() > MAX_SCHEMA_DEPTH {
                return Err(format!(
                    "schema element {i} nests {} levels deep; at most {MAX_SCHEMA_DEPTH} are read",
                    open.len()
                ));
            }
        }
        while open.last() == Some(&0) {
            open.pop();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The metadata of a whole Parquet file's bytes.
    fn footer(file: &[u8]) -> &[u8] {
        let tail: [u8; 8] = file[file.len() - 8..].try_into().unwrap();
        let len = metadata_len(&tail, file.len() as u64).unwrap();
        &file[file.len() - 8 - len..file.len() - 8]
    }

    #[test]
    fn footers_of_other_writers_pass() {
        // pyarrow (parquet-cpp): statistics, dictionary pages, logical types, nested columns,
        // key-value metadata, sorting columns, column orders (fixtures/pyarrow-parquet).
        for file in [
            &include_bytes!("../../../fixtures/pyarrow-parquet/recording.parquet")[..],
            &include_bytes!("../../../fixtures/pyarrow-parquet/rich-footer.parquet")[..],
        ] {
            check_metadata(footer(file)).unwrap();
        }
    }

    #[test]
    fn the_footer_length_must_fit_in_the_file() {
        let tail = |len: u32| {
            let mut t = [0u8; 8];
            t[..4].copy_from_slice(&len.to_le_bytes());
            t[4..].copy_from_slice(MAGIC);
            t
        };
        assert_eq!(metadata_len(&tail(100), 112), Ok(100));
        assert!(
            metadata_len(&tail(101), 112)
                .unwrap_err()
                .contains("101 bytes")
        );
        let mut bad = tail(10);
        bad[7] = b'2';
        assert!(metadata_len(&bad, 112).unwrap_err().contains("PAR1"));
    }

    #[test]
    fn counts_longer_than_the_bytes_left_are_refused() {
        // FileMetaData { 1: version 1, 3: num_rows 2, 6: created_by "ab",
        // 9 (not read): list<i32> [1, 2, 3], 10 (not read): true } then stop.
        let good = [
            0x15, 2, 0x26, 4, 0x38, 2, b'a', b'b', 0x39, 0x35, 2, 4, 6, 0x11, 0,
        ];
        check_metadata(&good).unwrap();
        // The schema list claims 2^40 elements (long form) in a few bytes.
        let huge = [0x29, 0xfc, 0x80, 0x80, 0x80, 0x80, 0x80, 0x20, 0];
        assert!(
            check_metadata(&huge)
                .unwrap_err()
                .contains("list of 1099511627776")
        );
        // created_by claims 100 bytes.
        let long = [0x68, 100, b'a', 0];
        assert!(check_metadata(&long).unwrap_err().contains("binary of 100"));
        // A missing stop.
        assert!(
            check_metadata(&[0x15, 2])
                .unwrap_err()
                .contains("end inside")
        );
    }

    #[test]
    fn a_field_of_the_wrong_type_is_refused_by_name() {
        // FileMetaData.schema (id 2) announced as an i32: the decoder would read the list its
        // id calls for from bytes that are none.
        let e = check_metadata(&[0x25, 0xff, 0x7f, 0]).unwrap_err();
        assert!(e.contains("FileMetaData.schema (id 2)"), "{e}");
        assert!(
            e.contains("has type i32; the format gives it type list"),
            "{e}"
        );
        // A long-form id (zero delta, zigzag i16 4 = row_groups) as a binary.
        let e = check_metadata(&[0x08, 8, 1, b'x', 0]).unwrap_err();
        assert!(e.contains("FileMetaData.row_groups (id 4)"), "{e}");
        // The schema as a list of i64 instead of a list of structs.
        let e = check_metadata(&[0x29, 0x16, 2, 0]).unwrap_err();
        assert!(
            e.contains("type i64") && e.contains("elements are of type struct"),
            "{e}"
        );
        // A boolean field (Statistics.is_max_value_exact) announced as an i32, nested in
        // FileMetaData.row_groups[0].columns[0].meta_data.statistics.
        let stats = [
            0x49, 0x1c, // row_groups: list of 1 struct
            0x19, 0x1c, // columns: list of 1 struct
            0x3c, // meta_data: struct
            0xcc, // statistics (id 12): struct
            0x75, 2, // is_max_value_exact (id 7) as an i32
            0, 0, 0, 0,
        ];
        let e = check_metadata(&stats).unwrap_err();
        assert!(e.contains("Statistics.is_max_value_exact (id 7)"), "{e}");
    }

    #[test]
    fn types_the_reader_cannot_skip_are_refused() {
        // Field 9 (not read by the decoder) as a set, a map, a UUID, a list of booleans.
        for (bytes, what) in [
            (&[0x9a, 0x15, 2, 0][..], "a set"),
            (&[0x9b, 0][..], "a map"),
            (&[0x9d, 0][..], "a uuid"),
            (&[0x99, 0x21, 1, 1, 0][..], "list of booleans"),
        ] {
            let e = check_metadata(bytes).unwrap_err();
            assert!(e.contains(what), "{what}: {e}");
        }
        assert!(
            check_metadata(&[0x1f, 0])
                .unwrap_err()
                .contains("FileMetaData.version")
        );
        assert!(
            check_metadata(&[0x9f, 0])
                .unwrap_err()
                .contains("type code 15")
        );
        // An empty list may carry no element type (fastparquet writes one so).
        check_metadata(&[0x59, 0x00, 0]).unwrap();
    }

    #[test]
    fn endless_nesting_is_refused() {
        // Structs in structs (field 9 of FileMetaData, then field 1 of each) …
        let mut structs = vec![0x9c];
        structs.extend(std::iter::repeat_n(0x1c, 200));
        assert!(check_metadata(&structs).unwrap_err().contains("deeper"));
        // … and lists of lists, which hold no field headers.
        let mut lists = vec![0x99];
        lists.extend(std::iter::repeat_n(0x19, 200));
        assert!(check_metadata(&lists).unwrap_err().contains("deeper"));
    }

    #[test]
    fn the_schema_nests_at_most_max_schema_depth_levels() {
        // A schema of `n` elements, each (but the last) with one child: `n - 1` levels.
        let chain = |n: usize| {
            let mut b = vec![0x29, 0xfc];
            b.push(n as u8); // n < 128: one varint byte
            for k in 0..n {
                let kids = u8::from(k + 1 < n);
                // SchemaElement { 4: name "c", 5: num_children } then stop.
                b.extend([0x48, 1, b'c', 0x15, kids * 2, 0]);
            }
            b.push(0);
            b
        };
        check_metadata(&chain(MAX_SCHEMA_DEPTH)).unwrap();
        let e = check_metadata(&chain(MAX_SCHEMA_DEPTH + 2)).unwrap_err();
        assert!(e.contains("nests 33 levels"), "{e}");
        // A flat schema: a root with three columns.
        assert_eq!(schema_depth(&[3, 0, 0, 0]), Ok(()));
        // Siblings do not add up: root → (a → b), (c → d).
        let mut wide = vec![2];
        wide.extend([1, 0, 1, 0]);
        assert_eq!(schema_depth(&wide), Ok(()));
        assert_eq!(schema_depth(&[-4, 0]), Ok(()));
    }
}
