//! CSV and Parquet recordings (DESIGN.md §3 contract), loaded whole with polars' eager API.

use std::fs::File;
use std::path::Path;

use polars::prelude::*;

use crate::dtype::Dtype;
use crate::error::{Error, Result};
use crate::recording::{BlockSource, Format, GroupInfo, ReadOptions, RecordingInfo, SampleBlock};

/// The name of the optional time column.
pub const TIME_COLUMN: &str = "time_s";

/// Relative tolerance on each `time_s` step against the first step.
///
/// 1e-3 accepts times printed with about six significant digits of the step (enough for
/// text exports of acquisition clocks) and still catches one dropped sample (a 100 % error)
/// and clock jumps of 0.1 % of a sample period.
pub const TIME_REL_TOL: f64 = 1e-3;

/// A table recording held in memory, yielded in blocks.
pub struct TableSource {
    info: RecordingInfo,
    channels: Vec<Vec<f64>>,
    pos: usize,
    block_samples: usize,
}

fn polars_err(file: &Path, e: PolarsError) -> Error {
    Error::Table {
        file: file.to_path_buf(),
        message: e.to_string(),
    }
}

impl TableSource {
    /// Loads and validates a CSV (with header) or Parquet file.
    pub fn open(path: &Path, format: Format, opts: &ReadOptions) -> Result<TableSource> {
        let file = || path.to_path_buf();
        let df = match format {
            Format::Csv => CsvReadOptions::default()
                .with_has_header(true)
                .with_infer_schema_length(None)
                .try_into_reader_with_file_path(Some(path.to_path_buf()))
                .and_then(|r| r.finish()),
            Format::Parquet => {
                let f = File::open(path).map_err(|source| Error::Io {
                    file: file(),
                    source,
                })?;
                ParquetReader::new(f).finish()
            }
            Format::Mcap => unreachable!("MCAP is not a table"),
        }
        .map_err(|e| match e {
            PolarsError::IO { error, .. } if error.kind() == std::io::ErrorKind::NotFound => {
                Error::Io {
                    file: file(),
                    source: std::io::Error::new(error.kind(), error.to_string()),
                }
            }
            e => polars_err(path, e),
        })?;
        let n_rows = df.height();
        if n_rows == 0 {
            return Err(Error::Empty { file: file() });
        }
        let mut names = Vec::new();
        let mut channels = Vec::new();
        let mut time: Option<Vec<f64>> = None;
        for col in df.columns() {
            let name = col.name().to_string();
            let dt = col.dtype();
            if !(dt.is_primitive_numeric() || dt.is_null()) {
                return Err(Error::NonNumericColumn {
                    file: file(),
                    column: name,
                    dtype: dt.to_string(),
                });
            }
            let values = col
                .cast(&DataType::Float64)
                .map_err(|e| polars_err(path, e))?;
            let ca = values.f64().map_err(|e| polars_err(path, e))?;
            let mut v = Vec::with_capacity(n_rows);
            for (row, x) in ca.iter().enumerate() {
                let bad = |what: &str| Error::BadCell {
                    file: file(),
                    row: row + 1,
                    column: name.clone(),
                    what: what.to_string(),
                };
                match x {
                    None => return Err(bad("missing value")),
                    Some(x) if x.is_nan() => return Err(bad("NaN")),
                    Some(x) if x.is_infinite() => {
                        return Err(bad(if x > 0.0 { "inf" } else { "-inf" }));
                    }
                    Some(x) => v.push(x),
                }
            }
            if name == TIME_COLUMN {
                time = Some(v);
            } else {
                names.push(name);
                channels.push(v);
            }
        }
        opts.check_required(path, &names)?;
        if names.is_empty() {
            return Err(Error::Empty { file: file() });
        }
        let sample_rate_hz = match (&time, opts.sample_rate_hz) {
            (Some(t), _) if t.len() >= 2 => 1.0 / uniform_step(path, t)?,
            (_, Some(r)) => r,
            _ => return Err(Error::NoTimebase { file: file() }),
        };
        for (c, name) in channels.iter_mut().zip(&names) {
            let s = opts.sensitivity(name);
            if s != 1.0 {
                c.iter_mut().for_each(|x| *x /= s);
            }
        }
        let n_ch = names.len();
        Ok(TableSource {
            info: RecordingInfo {
                file: file(),
                format,
                groups: vec![GroupInfo {
                    topic: path
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    channels: names.clone(),
                    dtype: Dtype::F64,
                    scale: vec![1.0; n_ch],
                }],
                channels: names,
                dtypes: vec![Dtype::F64; n_ch],
                full_scale: vec![None; n_ch],
                sample_rate_hz,
                start_index: 0,
                n_samples: Some(n_rows as u64),
            },
            channels,
            pos: 0,
            block_samples: opts.block_samples.max(1),
        })
    }
}

/// The mean step of `t`, after checking every step against the first within
/// [`TIME_REL_TOL`]. Rows are 1-based data rows (the header is not counted).
fn uniform_step(path: &Path, t: &[f64]) -> Result<f64> {
    let n = t.len();
    let dt = t[1] - t[0];
    for (i, w) in t.windows(2).enumerate() {
        let step = w[1] - w[0];
        if dt.is_nan() || dt <= 0.0 || (step - dt).abs() > TIME_REL_TOL * dt {
            return Err(Error::NonUniformTime {
                file: path.to_path_buf(),
                row: i + 2,
                expected: dt,
                got: step,
                tolerance: TIME_REL_TOL,
            });
        }
    }
    Ok((t[n - 1] - t[0]) / (n - 1) as f64)
}

impl BlockSource for TableSource {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn next_block(&mut self) -> Result<Option<SampleBlock>> {
        let n = self.channels[0].len();
        if self.pos >= n {
            return Ok(None);
        }
        let end = (self.pos + self.block_samples).min(n);
        let block = SampleBlock {
            first_index: self.pos as u64,
            channels: self
                .channels
                .iter()
                .map(|c| c[self.pos..end].to_vec())
                .collect(),
        };
        self.pos = end;
        Ok(Some(block))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::read_all;
    use crate::testutil::assert_rel_close;

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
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
    }
}
