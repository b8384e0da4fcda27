//! The page headers of a Parquet file checked before polars decodes the pages.
//!
//! Each column chunk is a run of pages, each a Thrift `PageHeader` followed by its
//! `compressed_page_size` bytes. Polars sizes its buffers by the header's counts (a validity
//! bitmap of `num_values` bits, a decompression buffer of `uncompressed_page_size` bytes), and
//! a negative count read as a size asks for exabytes: an allocation that fails aborts the
//! process. So every page of every column chunk the footer lists ([`super::parquet_footer`])
//! is walked first, by its header alone ([`super::parquet_thrift`]):
//!
//! - the chunk lies between the leading magic and the footer, its pages exactly fill it;
//! - each size is at least 0, the uncompressed one at most [`MAX_PAGE_BYTES`];
//! - each page's `num_values` is at least 0, at most [`MAX_PAGE_VALUES`] and at most the
//!   chunk's; a version-2 page's nulls, rows and level lengths fit in it.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};

use super::parquet_footer::{ChunkFacts, EMPTY, Footer, STATISTICS};
use super::parquet_thrift::{ENDS_INSIDE, Record, Shape, Ty, Walk};

/// The most values a page may hold: no writer's default comes near (pyarrow stops a page at
/// 20 000 rows or 1 MiB, polars at 1 MiB), and decoding one needs a buffer per value.
pub(super) const MAX_PAGE_VALUES: i64 = 1 << 24;

/// The largest uncompressed page accepted, bytes.
pub(super) const MAX_PAGE_BYTES: i64 = 256 << 20;

/// A page header is read in a first slice of this many bytes, grown ×4 while it is cut short,
/// up to [`MAX_HEADER_BYTES`].
const FIRST_HEADER_READ: usize = 4 << 10;

/// The longest page header accepted, bytes (statistics of long strings make long headers).
const MAX_HEADER_BYTES: usize = 16 << 20;

/// The leading magic `PAR1`, which no page overlaps.
const LEADING_MAGIC: i64 = 4;

static PAGE_HEADER: Shape = Shape {
    name: "PageHeader",
    fields: &[
        (1, "type", Ty::I32),
        (2, "uncompressed_page_size", Ty::I32),
        (3, "compressed_page_size", Ty::I32),
        (4, "crc", Ty::I32),
        (5, "data_page_header", Ty::Struct(&DATA_PAGE_HEADER)),
        (6, "index_page_header", Ty::Struct(&EMPTY)),
        (
            7,
            "dictionary_page_header",
            Ty::Struct(&DICTIONARY_PAGE_HEADER),
        ),
        (8, "data_page_header_v2", Ty::Struct(&DATA_PAGE_HEADER_V2)),
    ],
};

static DATA_PAGE_HEADER: Shape = Shape {
    name: "DataPageHeader",
    fields: &[
        (1, "num_values", Ty::I32),
        (2, "encoding", Ty::I32),
        (3, "definition_level_encoding", Ty::I32),
        (4, "repetition_level_encoding", Ty::I32),
        (5, "statistics", Ty::Struct(&STATISTICS)),
    ],
};

static DICTIONARY_PAGE_HEADER: Shape = Shape {
    name: "DictionaryPageHeader",
    fields: &[
        (1, "num_values", Ty::I32),
        (2, "encoding", Ty::I32),
        (3, "is_sorted", Ty::Bool),
    ],
};

static DATA_PAGE_HEADER_V2: Shape = Shape {
    name: "DataPageHeaderV2",
    fields: &[
        (1, "num_values", Ty::I32),
        (2, "num_nulls", Ty::I32),
        (3, "num_rows", Ty::I32),
        (4, "encoding", Ty::I32),
        (5, "definition_levels_byte_length", Ty::I32),
        (6, "repetition_levels_byte_length", Ty::I32),
        (7, "is_compressed", Ty::Bool),
        (8, "statistics", Ty::Struct(&STATISTICS)),
    ],
};

/// The counts of one page header (unchecked values).
#[derive(Debug, Default)]
struct PageFacts {
    uncompressed: Option<i64>,
    compressed: Option<i64>,
    num_values: Option<i64>,
    /// Nulls, rows and the two level lengths of a version-2 header.
    v2: [Option<i64>; 4],
}

impl Record for PageFacts {
    fn int(&mut self, shape: &Shape, id: i16, value: i64) -> Result<(), String> {
        match (shape.name, id) {
            ("PageHeader", 2) => self.uncompressed = Some(value),
            ("PageHeader", 3) => self.compressed = Some(value),
            ("DataPageHeader" | "DictionaryPageHeader" | "DataPageHeaderV2", 1) => {
                self.num_values = Some(value)
            }
            ("DataPageHeaderV2", 2) => self.v2[0] = Some(value),
            ("DataPageHeaderV2", 3) => self.v2[1] = Some(value),
            ("DataPageHeaderV2", 5) => self.v2[2] = Some(value),
            ("DataPageHeaderV2", 6) => self.v2[3] = Some(value),
            _ => {}
        }
        Ok(())
    }
}

/// Checks the pages of every column chunk of `footer` in `src`, whose pages must end by
/// `data_end` (where the footer begins), as the module docs say. The error names the row
/// group, the column and the file byte.
pub(super) fn check_pages(src: &mut File, footer: &Footer, data_end: u64) -> Result<(), String> {
    let data_end = i64::try_from(data_end).map_err(|_| "a file beyond 2^63 bytes".to_string())?;
    for (g, chunks) in footer.row_groups.iter().enumerate() {
        for (c, chunk) in chunks.iter().enumerate() {
            check_chunk(src, chunk, data_end)
                .map_err(|e| format!("row group {g}, column {c}: {e}"))?;
        }
    }
    Ok(())
}

fn check_chunk(src: &mut File, chunk: &ChunkFacts, data_end: i64) -> Result<(), String> {
    let (Some(num_values), Some(size), Some(data)) = (
        chunk.num_values,
        chunk.total_compressed_size,
        chunk.data_page_offset,
    ) else {
        return Err("the column metadata lacks num_values, its size or its first page".into());
    };
    let start = chunk.dictionary_page_offset.map_or(data, |d| d.min(data));
    let end = start.checked_add(size).filter(|_| size >= 0);
    let Some(end) = end.filter(|&e| start >= LEADING_MAGIC && e <= data_end) else {
        return Err(format!(
            "the chunk's {size} bytes from byte {start} do not lie between the magic and the \
             footer (byte {data_end})"
        ));
    };
    if !(0..=i64::MAX).contains(&num_values) {
        return Err(format!("the chunk holds {num_values} values"));
    }
    let mut at = start;
    while at < end {
        let page = read_header(src, at, end).map_err(|e| format!("page at byte {at}: {e}"))?;
        at = check_page(&page, at, end, num_values)
            .map_err(|e| format!("page at byte {at}: {e}"))?;
    }
    Ok(())
}

/// A page header's counts and its length, read at `at` from bytes that end by `end`.
fn read_header(src: &mut File, at: i64, end: i64) -> Result<(PageFacts, i64), String> {
    let left = usize::try_from(end - at).unwrap_or(usize::MAX);
    let mut want = FIRST_HEADER_READ.min(left);
    loop {
        let mut buf = vec![0u8; want];
        src.seek(SeekFrom::Start(at as u64))
            .and_then(|_| src.read_exact(&mut buf))
            .map_err(|e| format!("reading the page header: {e}"))?;
        let mut w = Walk::new(&buf, PageFacts::default());
        match w.known(Ty::Struct(&PAGE_HEADER), 0) {
            Ok(()) => {
                let len = w.at() as i64;
                return Ok((w.record, len));
            }
            Err(e) if e == ENDS_INSIDE && want < left.min(MAX_HEADER_BYTES) => {
                want = (want * 4).min(left).min(MAX_HEADER_BYTES);
            }
            Err(e) => return Err(e),
        }
    }
}

/// Checks one page's counts; returns where the next page begins.
fn check_page(
    (page, header_len): &(PageFacts, i64),
    at: i64,
    end: i64,
    chunk_values: i64,
) -> Result<i64, String> {
    let (Some(uncompressed), Some(compressed)) = (page.uncompressed, page.compressed) else {
        return Err("the header lacks its sizes".into());
    };
    if !(0..=MAX_PAGE_BYTES).contains(&uncompressed) {
        return Err(format!(
            "an uncompressed size of {uncompressed} bytes; at most {MAX_PAGE_BYTES} are read"
        ));
    }
    let next = at + header_len + compressed;
    if compressed < 0 || next > end {
        return Err(format!(
            "a compressed size of {compressed} bytes where the column chunk has {} left",
            end - at - header_len
        ));
    }
    if let Some(n) = page.num_values {
        let most = MAX_PAGE_VALUES.min(chunk_values);
        if !(0..=most).contains(&n) {
            return Err(format!(
                "{n} values; a page holds at most {most} (the chunk's {chunk_values}, and at \
                 most {MAX_PAGE_VALUES})"
            ));
        }
        let [nulls, rows, def, rep] = page.v2;
        for (v, what) in [(nulls, "nulls"), (rows, "rows")] {
            if v.is_some_and(|v| !(0..=n).contains(&v)) {
                return Err(format!("{} {what} in a page of {n} values", v.unwrap_or(0)));
            }
        }
        let levels = def.unwrap_or(0).checked_add(rep.unwrap_or(0));
        if def.unwrap_or(0) < 0 || rep.unwrap_or(0) < 0 || levels.is_none_or(|l| l > compressed) {
            return Err(format!(
                "level lengths {def:?} and {rep:?} in a page of {compressed} bytes"
            ));
        }
    }
    Ok(next)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::parquet_footer::{check_metadata, metadata_len};
    use crate::testutil::fixtures_dir;

    /// The footer facts of the file at `path`, and where its footer begins.
    fn footer_of(path: &std::path::Path) -> (Footer, u64) {
        let bytes = std::fs::read(path).unwrap();
        let tail: [u8; 8] = bytes[bytes.len() - 8..].try_into().unwrap();
        let len = metadata_len(&tail, bytes.len() as u64).unwrap();
        let start = bytes.len() - 8 - len;
        (
            check_metadata(&bytes[start..bytes.len() - 8]).unwrap(),
            start as u64,
        )
    }

    fn check(path: &std::path::Path) -> Result<(), String> {
        let (footer, data_end) = footer_of(path);
        check_pages(&mut File::open(path).unwrap(), &footer, data_end)
    }

    #[test]
    fn the_pages_of_other_writers_pass() {
        for f in [
            "pyarrow-parquet/recording.parquet",
            "pyarrow-parquet/rich-footer.parquet",
        ] {
            let path = fixtures_dir().join(f);
            let (footer, _) = footer_of(&path);
            assert!(footer.row_groups.len() >= 3, "{f}: row groups");
            assert_eq!(check(&path), Ok(()), "{f}");
        }
    }

    #[test]
    fn a_negative_page_count_is_refused_by_place() {
        // A page whose num_values was corrupted to −258: polars sized a validity bitmap for
        // 2^64 − 258 bits from it and aborted (fixtures/bad/README.md).
        let e = check(&fixtures_dir().join("bad/fuzz/polars-page-negative-values.parquet"))
            .unwrap_err();
        assert!(
            e.starts_with("row group 0, column 1: page at byte 2673"),
            "{e}"
        );
        assert!(e.contains("-258 values"), "{e}");
    }

    #[test]
    fn page_counts_must_fit_the_page_and_the_chunk() {
        let page = |uncompressed, compressed, values, v2: [Option<i64>; 4]| {
            (
                PageFacts {
                    uncompressed: Some(uncompressed),
                    compressed: Some(compressed),
                    num_values: Some(values),
                    v2,
                },
                10,
            )
        };
        let none = [None; 4];
        // A page of 10 header bytes and 90 data bytes at byte 100, in a chunk ending at 200.
        assert_eq!(check_page(&page(90, 90, 50, none), 100, 200, 80), Ok(200));
        for (p, what) in [
            (page(-1, 90, 50, none), "uncompressed size of -1"),
            (page(MAX_PAGE_BYTES + 1, 90, 50, none), "uncompressed size"),
            (page(90, -5, 50, none), "compressed size of -5"),
            (page(90, 91, 50, none), "compressed size of 91"),
            (page(90, 90, 81, none), "81 values"),
            (page(90, 90, -1, none), "-1 values"),
            (page(90, 90, 50, [Some(51), None, None, None]), "51 nulls"),
            (page(90, 90, 50, [None, Some(-2), None, None]), "-2 rows"),
            (
                page(90, 90, 50, [None, None, Some(60), Some(31)]),
                "level lengths",
            ),
        ] {
            let e = check_page(&p, 100, 200, 80).unwrap_err();
            assert!(e.contains(what), "{what}: {e}");
        }
        let no_sizes = (PageFacts::default(), 10);
        assert!(
            check_page(&no_sizes, 100, 200, 80)
                .unwrap_err()
                .contains("sizes")
        );
    }

    #[test]
    fn a_chunk_must_lie_between_the_magic_and_the_footer() {
        let chunk = |start: i64, size: i64| ChunkFacts {
            num_values: Some(10),
            total_compressed_size: Some(size),
            data_page_offset: Some(start),
            dictionary_page_offset: None,
        };
        let path = fixtures_dir().join("pyarrow-parquet/recording.parquet");
        let mut f = File::open(&path).unwrap();
        for (c, what) in [
            (chunk(0, 10), "from byte 0"),
            (chunk(4, -1), "-1 bytes"),
            (chunk(100, 1000), "footer (byte 500)"),
            (chunk(i64::MAX - 1, 10), "bytes from byte"),
        ] {
            let e = check_chunk(&mut f, &c, 500).unwrap_err();
            assert!(e.contains(what), "{what}: {e}");
        }
        let missing = ChunkFacts::default();
        assert!(
            check_chunk(&mut f, &missing, 500)
                .unwrap_err()
                .contains("lacks")
        );
    }
}
