use std::fs::File;
use std::path::PathBuf;

use super::*;
use crate::recording::{collect, read_all};
use crate::testutil::assert_rel_close;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The columns of a file read whole by polars (the reference for the blocks).
fn whole_file(path: &Path) -> Vec<(String, Vec<f64>)> {
    let df = if path.extension().is_some_and(|e| e == "csv") {
        CsvReadOptions::default()
            .with_has_header(true)
            .with_infer_schema_length(None)
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .unwrap()
            .finish()
            .unwrap()
    } else {
        ParquetReader::new(File::open(path).unwrap())
            .finish()
            .unwrap()
    };
    df.columns()
        .iter()
        .map(|c| {
            let v = c.cast(&DataType::Float64).unwrap();
            let v = v.f64().unwrap().into_no_null_iter().collect();
            (c.name().to_string(), v)
        })
        .collect()
}

fn opts(block_samples: usize) -> ReadOptions {
    ReadOptions {
        block_samples,
        ..Default::default()
    }
}

/// The blocks of a source, checking that they are full (but the last) and contiguous.
fn blocks(src: &mut TableSource, block_samples: usize) -> Vec<SampleBlock> {
    let mut out: Vec<SampleBlock> = Vec::new();
    while let Some(b) = src.next_block().unwrap() {
        let next = out.last().map_or(0, |p| p.first_index + p.len() as u64);
        assert_eq!(b.first_index, next, "blocks are contiguous");
        if let Some(p) = out.last() {
            assert_eq!(p.len(), block_samples, "only the last block is short");
        }
        assert!(!b.is_empty() && b.len() <= block_samples);
        out.push(b);
    }
    assert!(src.next_block().unwrap().is_none(), "the end stays the end");
    out
}

/// Rows of a sampled signal: `time_s` at 1/fs, an integer ramp and a float channel.
fn signal_csv(n: usize, fs: f64, cell: impl Fn(usize, usize) -> Option<String>) -> String {
    let mut text = String::from("time_s,ramp,x\n");
    for i in 0..n {
        let t = cell(i, 0).unwrap_or_else(|| format!("{}", i as f64 / fs));
        let r = cell(i, 1).unwrap_or_else(|| format!("{}", i as i64 - 300));
        let x = cell(i, 2).unwrap_or_else(|| format!("{}", (i as f64 * 0.37).sin() * 1e3));
        text += &format!("{t},{r},{x}\n");
    }
    text
}

fn signal_parquet(path: &Path, n: usize, fs: f64, x: impl Fn(usize) -> f64, row_group: usize) {
    let t: Vec<f64> = (0..n).map(|i| i as f64 / fs).collect();
    let ramp: Vec<i32> = (0..n).map(|i| i as i32 - 300).collect();
    let x: Vec<f64> = (0..n).map(x).collect();
    let mut df = DataFrame::new_infer_height(vec![
        Column::new("time_s".into(), &t),
        Column::new("ramp".into(), &ramp),
        Column::new("x".into(), &x),
    ])
    .unwrap();
    ParquetWriter::new(File::create(path).unwrap())
        .with_row_group_size(Some(row_group))
        .finish(&mut df)
        .unwrap();
}

/// The blocks of `path` hold exactly the samples of a whole-file read, and the header facts
/// (rate, row count) are those of all the rows.
fn assert_blocks_equal_whole_file(path: &Path, block_samples: usize) {
    let want = whole_file(path);
    let o = ReadOptions {
        sensitivities: [("x".to_string(), 4.0)].into(),
        ..opts(block_samples)
    };
    let format = if path.extension().is_some_and(|e| e == "csv") {
        Format::Csv
    } else {
        Format::Parquet
    };
    let mut src = TableSource::open(path, format, &o).unwrap();
    let n = want[0].1.len();
    assert!(n > 5 * block_samples, "the file spans several blocks");
    let t = &want[0].1;
    let rate = 1.0 / ((t[n - 1] - t[0]) / (n - 1) as f64);
    assert_eq!(src.info().sample_rate_hz, rate, "rate from the mean step");
    assert_eq!(src.info().n_samples, Some(n as u64));
    assert_eq!(src.info().channels, ["ramp", "x"]);
    let got = blocks(&mut src, block_samples);
    for (k, (name, want)) in want[1..].iter().enumerate() {
        let s = if name == "x" { 4.0 } else { 1.0 };
        let got: Vec<u64> = got
            .iter()
            .flat_map(|b| b.channels[k].iter().map(|x| x.to_bits()))
            .collect();
        let want: Vec<u64> = want.iter().map(|x| (x / s).to_bits()).collect();
        assert!(
            got == want,
            "channel {name}: blocks differ from the whole file"
        );
    }
}

#[test]
fn csv_blocks_equal_a_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(
        dir.path(),
        "long.csv",
        &signal_csv(1050, 2048.0, |_, _| None),
    );
    assert_blocks_equal_whole_file(&p, 100);
    assert_blocks_equal_whole_file(&p, 1);
    // Times with six significant digits of the step: the rate is the mean step, not the first.
    let p = write(
        dir.path(),
        "rounded.csv",
        &signal_csv(700, 3000.0, |i, c| {
            (c == 0).then(|| format!("{:.9}", i as f64 / 3000.0))
        }),
    );
    assert_blocks_equal_whole_file(&p, 64);
}

#[test]
fn parquet_blocks_equal_a_whole_file_read() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("long.parquet");
    // Row groups of 300 rows: slices of 128 cross their boundaries.
    signal_parquet(&p, 2100, 512.0, |i| (i as f64).sqrt(), 300);
    assert_blocks_equal_whole_file(&p, 128);
    assert_blocks_equal_whole_file(&p, 300);
}

#[test]
fn csv_layouts_read_like_polars_reads_the_whole_file() {
    let rows: String = (0..40).map(|i| format!("{},{}\r\n", i, i * i)).collect();
    let cases = [
        ("crlf", format!("time_s,a\r\n{rows}")),
        ("no final line end", format!("time_s,a\n0,5\n1,6\n2,7")),
        (
            "quoted header",
            format!("\"time_s\",\"a\"\n0,1\n1,\"2\"\n2,3\n3,4\n"),
        ),
        (
            "byte-order mark",
            format!("\u{feff}time_s,a\n0,1\n1,2\n2,3\n3,4\n"),
        ),
        (
            "blank lines first",
            format!("\n\r\ntime_s,a\n0,1\n1,2\n2,3\n3,4\n"),
        ),
        (
            "floats after ints",
            format!("time_s,a\n0,1\n1,2\n2,3\n3,4.5\n"),
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (what, text) in cases {
        let p = write(dir.path(), "layout.csv", &text);
        let want = whole_file(&p);
        for block_samples in [1, 3, 1000] {
            let mut src = TableSource::open(&p, Format::Csv, &opts(block_samples)).unwrap();
            let n = want[0].1.len();
            assert_eq!(src.info().n_samples, Some(n as u64), "{what}");
            assert_eq!(src.info().channels, ["a"], "{what}");
            let got: Vec<f64> = blocks(&mut src, block_samples)
                .into_iter()
                .flat_map(|b| b.channels[0].clone())
                .collect();
            assert_eq!(got, want[1].1, "{what}, blocks of {block_samples}");
        }
    }
}

/// Opens a table and reads blocks until an error; returns it with the rows read before it.
fn error_after_blocks(path: &Path, o: &ReadOptions) -> (usize, Error) {
    let format = if path.extension().is_some_and(|e| e == "csv") {
        Format::Csv
    } else {
        Format::Parquet
    };
    first_error(&mut TableSource::open(path, format, o).unwrap())
}

/// Reads blocks until an error; returns it with the rows read before it.
fn first_error(src: &mut TableSource) -> (usize, Error) {
    let mut rows = 0;
    let e = loop {
        match src.next_block() {
            Ok(Some(b)) => rows += b.len(),
            Ok(None) => panic!("{}: no error after {rows} rows", src.info().file.display()),
            Err(e) => break e,
        }
    };
    assert!(
        src.next_block().unwrap().is_none(),
        "no blocks after the error"
    );
    (rows, e)
}

#[test]
fn late_bad_cells_are_errors_after_the_blocks_before() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(usize, usize, &str, &str); 4] = [
        (950, 2, "NaN", "NaN"),
        (951, 1, "", "missing value"),
        (999, 2, "-inf", "-inf"),
        (901, 0, "inf", "inf"),
    ];
    for (row, column, cell, what) in cases {
        let text = signal_csv(1000, 100.0, |i, c| {
            (i + 1 == row && c == column).then(|| cell.to_string())
        });
        let p = write(dir.path(), "late.csv", &text);
        let (rows, e) = error_after_blocks(&p, &opts(100));
        assert_eq!(rows, 900, "{e}");
        let name = ["time_s", "ramp", "x"][column];
        assert!(
            matches!(&e, Error::BadCell { row: r, column: c, what: w, .. }
                if *r == row && c == name && w == what),
            "{e}"
        );
    }
    // A last block of one blank line: a row of missing values, though polars alone would
    // read the block's columns as text.
    let mut text = String::from("a,b\n");
    for i in 0..1000 {
        text += &format!("{i},{}\n", 2 * i);
    }
    text.push('\n');
    let p = write(dir.path(), "blank.csv", &text);
    let o = ReadOptions {
        sample_rate_hz: Some(100.0),
        ..opts(100)
    };
    let (rows, e) = error_after_blocks(&p, &o);
    assert_eq!(rows, 1000);
    assert!(
        matches!(&e, Error::BadCell { row: 1001, column, what, .. } if column == "a" && what == "missing value"),
        "{e}"
    );
    let p = dir.path().join("late.parquet");
    signal_parquet(
        &p,
        1000,
        100.0,
        |i| if i == 876 { f64::NAN } else { 1.0 },
        256,
    );
    let (rows, e) = error_after_blocks(&p, &opts(100));
    assert_eq!(rows, 800);
    assert!(
        matches!(&e, Error::BadCell { row: 877, column, what, .. } if column == "x" && what == "NaN"),
        "{e}"
    );
}

#[test]
fn a_late_non_numeric_cell_names_its_column() {
    let dir = tempfile::tempdir().unwrap();
    let text = signal_csv(1000, 100.0, |i, c| {
        (i == 720 && c == 1).then(|| "n/a".into())
    });
    let p = write(dir.path(), "text.csv", &text);
    let (rows, e) = error_after_blocks(&p, &opts(100));
    assert_eq!(rows, 700);
    assert!(
        matches!(&e, Error::NonNumericColumn { column, .. } if column == "ramp"),
        "{e}"
    );
}

#[test]
fn time_steps_are_checked_across_block_boundaries() {
    let dir = tempfile::tempdir().unwrap();
    // Row 501 starts the sixth block of 100: its step from row 500 ends the fifth.
    for (bad_row, rows_before) in [(501, 500), (777, 700), (1000, 900)] {
        let text = signal_csv(1000, 100.0, |i, c| {
            (c == 0 && i + 1 >= bad_row).then(|| format!("{}", (i as f64 + 0.5) / 100.0))
        });
        let p = write(dir.path(), "steps.csv", &text);
        let (rows, e) = error_after_blocks(&p, &opts(100));
        assert_eq!(rows, rows_before, "{e}");
        let Error::NonUniformTime {
            row, expected, got, ..
        } = &e
        else {
            panic!("{e}")
        };
        assert_eq!(*row, bad_row);
        assert_rel_close(*expected, 0.01, 1e-9, "first step");
        assert_rel_close(*got, 0.015, 1e-9, "step at the jump");
    }
    // A clock that stops: a zero step is not the first step either.
    let text = signal_csv(400, 100.0, |i, c| (c == 0 && i == 301).then(|| "3".into()));
    let p = write(dir.path(), "stop.csv", &text);
    let (rows, e) = error_after_blocks(&p, &opts(100));
    assert_eq!(rows, 300);
    assert!(matches!(e, Error::NonUniformTime { row: 302, .. }), "{e}");
}

#[test]
fn a_last_time_without_a_rate_reports_the_bad_row_at_open() {
    let dir = tempfile::tempdir().unwrap();
    // The mean step needs the last time; when it is not a number, the row is named at open.
    let text = signal_csv(1000, 100.0, |i, c| {
        (i == 999 && c == 0).then(|| "NaN".into())
    });
    let p = write(dir.path(), "last.csv", &text);
    let e = TableSource::open(&p, Format::Csv, &opts(100))
        .err()
        .unwrap();
    assert!(
        matches!(&e, Error::BadCell { row: 1000, column, what, .. } if column == "time_s" && what == "NaN"),
        "{e}"
    );
    // A last time before the first: the step that goes back is named.
    let text = signal_csv(1000, 100.0, |i, c| {
        (i == 999 && c == 0).then(|| "-1".into())
    });
    let p = write(dir.path(), "back.csv", &text);
    let e = TableSource::open(&p, Format::Csv, &opts(100))
        .err()
        .unwrap();
    assert!(matches!(e, Error::NonUniformTime { row: 1000, .. }), "{e}");
}

#[test]
fn the_reader_holds_one_block_of_rows_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let n = 20_000;
    let csv = write(dir.path(), "big.csv", &signal_csv(n, 1000.0, |_, _| None));
    let parquet = dir.path().join("big.parquet");
    // One row group: a whole-row-group read would hold every row.
    signal_parquet(&parquet, n, 1000.0, |i| i as f64, n);
    for (path, format) in [(csv, Format::Csv), (parquet, Format::Parquet)] {
        let mut src = TableSource::open(&path, format, &opts(512)).unwrap();
        let mut rows = 0;
        while let Some(b) = src.next_block().unwrap() {
            rows += b.len();
            assert!(
                src.max_frame_rows <= 512,
                "{format:?}: {}",
                src.max_frame_rows
            );
        }
        assert_eq!(rows, n);
        assert_eq!(src.max_frame_rows, 512, "{format:?}");
    }
}

#[test]
fn a_file_cut_while_read_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    // Larger than the reader's buffer, so that the cut is seen.
    let n = 50_000;
    let text = signal_csv(n, 100.0, |_, _| None);
    assert!(text.len() > 4 * csv::READ_BYTES);
    let p = write(dir.path(), "cut.csv", &text);
    let mut src = TableSource::open(&p, Format::Csv, &opts(1000)).unwrap();
    assert_eq!(src.next_block().unwrap().unwrap().len(), 1000);
    // Cut at a line end, so that every row left is valid.
    let cut = text.match_indices('\n').nth(n / 2).unwrap().0 + 1;
    std::fs::OpenOptions::new()
        .write(true)
        .open(&p)
        .unwrap()
        .set_len(cut as u64)
        .unwrap();
    let (rows, e) = first_error(&mut src);
    assert!(1000 + rows < n, "{rows}");
    assert!(
        matches!(&e, Error::Table { message, .. } if message.contains("changed while being read")),
        "{e}"
    );
}

#[test]
fn csv_with_time_column() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("time_s,base,disk1\n");
    for i in 0..100 {
        text += &format!("{},{},{}\n", i as f64 / 512.0, i, -2 * i);
    }
    let p = write(dir.path(), "a.csv", &text);
    let o = ReadOptions {
        sensitivities: [("disk1".to_string(), 2.0)].into(),
        block_samples: 30,
        ..Default::default()
    };
    let rec = read_all(&p, &o).unwrap();
    assert_rel_close(rec.info.sample_rate_hz, 512.0, 1e-12, "rate from time_s");
    assert_eq!(rec.info.channels, ["base", "disk1"]);
    assert_eq!(rec.info.n_samples, Some(100));
    assert_eq!(rec.channels[0][99], 99.0);
    assert_eq!(rec.channels[1][99], -99.0);
    assert_eq!(rec.segments, vec![(0, 0)]);
}

#[test]
fn csv_without_time_needs_rate() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "b.csv", "a,b\n1,2\n3,4\n");
    let e = read_all(&p, &ReadOptions::default()).unwrap_err();
    assert!(matches!(e, Error::NoTimebase { .. }), "{e}");
    let rec = read_all(
        &p,
        &ReadOptions {
            sample_rate_hz: Some(100.0),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(rec.info.sample_rate_hz, 100.0);
    assert_eq!(rec.channels, vec![vec![1.0, 3.0], vec![2.0, 4.0]]);
}

#[test]
fn csv_errors_name_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let o = ReadOptions {
        sample_rate_hz: Some(1.0),
        ..Default::default()
    };
    let p = write(dir.path(), "c.csv", "a,b\n1,2\n3,NaN\n");
    let e = read_all(&p, &o).unwrap_err();
    assert!(
        matches!(e, Error::BadCell { row: 2, ref column, ref what, .. } if column == "b" && what == "NaN"),
        "{e}"
    );
    let p = write(dir.path(), "d.csv", "a,b\n1,2\n3,\n");
    let e = read_all(&p, &o).unwrap_err();
    assert!(
        matches!(e, Error::BadCell { row: 2, ref what, .. } if what == "missing value"),
        "{e}"
    );
    let p = write(dir.path(), "e.csv", "a,label\n1,x\n2,y\n");
    let e = read_all(&p, &o).unwrap_err();
    assert!(
        matches!(e, Error::NonNumericColumn { ref column, .. } if column == "label"),
        "{e}"
    );
    let p = write(dir.path(), "f.csv", "a,b\n1,2\n");
    let e = read_all(
        &p,
        &ReadOptions {
            channels: vec!["c".into()],
            ..o.clone()
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, Error::MissingChannel { ref channel, ref present, .. } if channel == "c" && present == &["a", "b"]),
        "{e}"
    );
    let p = write(dir.path(), "g.csv", "a,b\n");
    let e = read_all(&p, &o).unwrap_err();
    assert!(matches!(e, Error::Empty { .. }), "{e}");
    let p = write(dir.path(), "h.csv", "");
    let e = read_all(&p, &o).unwrap_err();
    assert!(matches!(e, Error::Table { .. }), "{e}");
    let e = read_all(&dir.path().join("absent.csv"), &o).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
}

#[test]
fn parquet_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.parquet");
    let t: Vec<f64> = (0..64).map(|i| i as f64 * 0.25).collect();
    let a: Vec<f64> = (0..64).map(|i| (i as f64).sqrt()).collect();
    let b: Vec<i32> = (0..64).map(|i| i * 3 - 7).collect();
    let mut df = DataFrame::new_infer_height(vec![
        Column::new("time_s".into(), &t),
        Column::new("a".into(), &a),
        Column::new("b".into(), &b),
    ])
    .unwrap();
    ParquetWriter::new(File::create(&p).unwrap())
        .finish(&mut df)
        .unwrap();
    let rec = read_all(&p, &ReadOptions::default()).unwrap();
    assert_eq!(rec.info.format, Format::Parquet);
    assert_eq!(rec.info.sample_rate_hz, 4.0);
    assert_eq!(rec.channels[0], a);
    assert_eq!(
        rec.channels[1],
        b.iter().map(|&x| x as f64).collect::<Vec<_>>()
    );
    let mut src = TableSource::open(&p, Format::Parquet, &opts(10)).unwrap();
    assert_eq!(collect(&mut src).unwrap().channels, rec.channels);
}

#[test]
fn only_panics_inside_polars_are_contained() {
    assert!(crate::panic_is_contained(
        "/home/u/.cargo/registry/src/index.crates.io-x/polars-parquet-0.55.2/src/lib.rs"
    ));
    assert!(crate::panic_is_contained(
        "polars-utils-0.55.2/src/range.rs"
    ));
    assert!(!crate::panic_is_contained("ingest/src/table/mod.rs"));
    assert!(!crate::panic_is_contained(
        "/rustc/abc/library/core/src/slice/index.rs"
    ));
}

/// A file another writer made (pyarrow, `fixtures/pyarrow-parquet/make.py`): channels of
/// three physical types (f32, f64, i16 with a dictionary), several row groups, snappy pages.
#[test]
fn a_pyarrow_parquet_file_reads_as_its_script_defines_it() {
    let p = crate::testutil::fixtures_dir().join("pyarrow-parquet/recording.parquet");
    let rec = read_all(&p, &ReadOptions::default()).unwrap();
    assert_eq!(rec.info.sample_rate_hz, 1000.0);
    assert_eq!(rec.info.channels, ["base", "disk1", "disk2"]);
    assert_eq!(rec.channels[0].len(), 3000);
    for i in 0..3000 {
        let t = i as f64 / 1000.0;
        let base = (2.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin()) as f32;
        assert_eq!(rec.channels[0][i], f64::from(base), "base[{i}]");
        let disk1 = 0.5 * (2.0 * std::f64::consts::PI * 13.0 * t).cos() + 0.1 * t;
        assert!((rec.channels[1][i] - disk1).abs() <= 1e-12, "disk1[{i}]");
        assert_eq!(
            rec.channels[2][i],
            ((37 * i) % 2001) as f64 - 1000.0,
            "disk2[{i}]"
        );
    }
    let mut src = TableSource::open(&p, Format::Parquet, &opts(333)).unwrap();
    assert_eq!(collect(&mut src).unwrap().channels, rec.channels);
}

/// A Parquet column that is not numbers is refused by name when the file is opened, whatever
/// its type (`rich-footer.parquet` has strings, dates, times, decimals, lists, structs).
#[test]
fn a_non_numeric_parquet_column_is_named_at_open() {
    let p = crate::testutil::fixtures_dir().join("pyarrow-parquet/rich-footer.parquet");
    match TableSource::open(&p, Format::Parquet, &opts(10)) {
        Err(Error::NonNumericColumn { column, dtype, .. }) => {
            assert_eq!((column.as_str(), dtype.as_str()), ("name", "str"));
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("opened"),
    }
    let dir = tempfile::tempdir().unwrap();
    let q = dir.path().join("flags.parquet");
    let mut df = DataFrame::new_infer_height(vec![
        Column::new("x".into(), &[1.0f64, 2.0]),
        Column::new("ok".into(), &[true, false]),
    ])
    .unwrap();
    ParquetWriter::new(File::create(&q).unwrap())
        .finish(&mut df)
        .unwrap();
    let e = TableSource::open(&q, Format::Parquet, &opts(10))
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        format!("{}: column `ok` is not numeric (type bool)", q.display())
    );
}
