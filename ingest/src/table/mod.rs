//! CSV and Parquet recordings, streamed in blocks with polars' eager API.
//!
//! A table has one column per channel and either a uniform `time_s` column or a sample rate
//! given by the caller. The rows are read [`ReadOptions::block_samples`] at a time
//! (`csv.rs`: whole records of the text; `parquet.rs`: row slices, decoding only the pages
//! they touch), so memory is bounded by one block whatever the length of the file. Every block is
//! checked as it is read: numeric columns, no missing, NaN or infinite cell, and `time_s` steps
//! uniform across block boundaries. The first block is read and checked when the file is
//! opened; a problem in a later block is returned after the blocks before it.
//!
//! The number of rows is known at open (Parquet: from the metadata; CSV: from a scan counting
//! the records without parsing them), and so is the sample rate from `time_s`: the mean step
//! between the first and the last row, like a whole-file read.

mod csv;
mod parquet;
mod parquet_footer;
mod parquet_pages;
mod parquet_thrift;

use std::path::Path;

use polars::prelude::*;

use crate::dtype::Dtype;
use crate::error::{Error, Result};
use crate::recording::{
    BlockSource, Format, GroupInfo, ReadOptions, RecordingInfo, SampleBlock, step_until_stopped,
};

/// The name of the optional time column.
pub const TIME_COLUMN: &str = "time_s";

/// Relative tolerance on each `time_s` step against the first step.
///
/// 1e-3 accepts times printed with about six significant digits of the step (enough for
/// text exports of acquisition clocks) and still catches one dropped sample (a 100 % error)
/// and clock jumps of 0.1 % of a sample period.
pub const TIME_REL_TOL: f64 = 1e-3;

/// The rows of a table file, read a slice at a time.
enum Rows {
    Csv(csv::CsvRows),
    Parquet(parquet::ParquetRows),
}

impl Rows {
    fn open(path: &Path, format: Format) -> Result<Rows> {
        Ok(match format {
            Format::Csv => Rows::Csv(csv::CsvRows::open(path)?),
            Format::Parquet => Rows::Parquet(parquet::ParquetRows::open(path)?),
            Format::Mcap => unreachable!("MCAP is not a table"),
        })
    }

    /// The number of data rows of the file.
    fn n_rows(&self) -> usize {
        match self {
            Rows::Csv(r) => r.n_rows(),
            Rows::Parquet(r) => r.n_rows(),
        }
    }

    /// The next at most `max` rows, all columns; `None` after the last row.
    fn next_frame(&mut self, max: usize) -> Result<Option<DataFrame>> {
        match self {
            Rows::Csv(r) => r.next_frame(max),
            Rows::Parquet(r) => r.next_frame(max),
        }
    }

    /// Whether the column types of a frame of `rows` rows are inferred from those rows alone.
    fn part_inferred(&self, rows: usize) -> bool {
        matches!(self, Rows::Csv(_)) && rows < self.n_rows()
    }

    /// The `time_s` value of the last row, if it reads as a finite number. Whatever is wrong
    /// with the row otherwise is found when its block is read.
    fn last_time(&mut self) -> Option<f64> {
        let df = match self {
            Rows::Csv(r) => r.last_row(),
            Rows::Parquet(r) => r.last_row(TIME_COLUMN),
        };
        let column = df
            .ok()?
            .column(TIME_COLUMN)
            .ok()?
            .cast(&DataType::Float64)
            .ok()?;
        let times = column.f64().ok()?;
        // A file whose metadata counts more rows than it holds gives no last row (polars' `get`
        // would panic on it); the block reads say what is wrong.
        if times.is_empty() {
            return None;
        }
        times.get(0).filter(|t| t.is_finite())
    }
}

/// The error of a table whose rows end after `read` of the `counted` its header promised.
fn rows_missing(file: &Path, read: usize, counted: usize) -> Error {
    Error::Table {
        file: file.to_path_buf(),
        message: format!(
            "{read} data rows read, {counted} counted when the file was opened: it is damaged (a \
             Parquet row count its pages do not hold) or it changed while being read"
        ),
    }
}

fn polars_err(file: &Path, e: PolarsError) -> Error {
    Error::Table {
        file: file.to_path_buf(),
        message: e.to_string(),
    }
}

/// Whether a panic raised at `source_file` (its location's file, as a panic hook sees it) is one
/// this crate catches and turns into an error naming the recording: a panic inside polars, on
/// the reading thread or on polars' own pool (which hands it back to the reading thread). A
/// panic hook can leave those unprinted, as `ident`'s does.
pub fn panic_is_contained(source_file: &str) -> bool {
    source_file.contains("/polars-") || source_file.starts_with("polars-")
}

/// Installs a panic hook that leaves the panics [`panic_is_contained`] says this crate contains
/// unreported (the error that names the file says it) and hands every other panic to `other`
/// (typically the hook `std::panic::take_hook` returned).
pub fn hook_uncontained_panics(
    other: Box<dyn Fn(&std::panic::PanicHookInfo<'_>) + Send + Sync + 'static>,
) {
    std::panic::set_hook(Box::new(move |info| {
        if !info
            .location()
            .is_some_and(|l| panic_is_contained(l.file()))
        {
            other(info);
        }
    }));
}

/// Runs a polars read of `file`. Polars' decoders may panic on a malformed file (a corrupted
/// Parquet footer, say) instead of returning an error; that panic is caught here and becomes a
/// [`Error::Table`] naming the file, so a bad file is refused like any other.
fn guarded<T>(file: &Path, read: impl FnOnce() -> PolarsResult<T>) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(read)) {
        Ok(result) => result.map_err(|e| polars_err(file, e)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "the decoder stopped".into());
            Err(Error::Table {
                file: file.to_path_buf(),
                message: format!("malformed file: {what}"),
            })
        }
    }
}

/// Every column of a frame as `f64`, after checking its type and every cell. `first_row` is
/// the 0-based data row of the frame's first row; errors name 1-based data rows.
///
/// With `part_inferred` (column types inferred from these rows only, not the whole file), a
/// column of empty cells only reads as text; it is taken as missing values, as it would be
/// in a numeric column of the whole file.
fn frame_values(
    file: &Path,
    df: &DataFrame,
    first_row: usize,
    part_inferred: bool,
) -> Result<Vec<(String, Vec<f64>)>> {
    let mut out = Vec::with_capacity(df.width());
    for col in df.columns() {
        let name = col.name().to_string();
        // A damaged file can give a column fewer values than the frame has rows.
        if col.len() != df.height() {
            return Err(Error::Table {
                file: file.to_path_buf(),
                message: format!(
                    "column `{name}` holds {} values in the {} rows from row {}: the file is \
                     damaged",
                    col.len(),
                    df.height(),
                    first_row + 1
                ),
            });
        }
        let dt = col.dtype();
        let all_missing = part_inferred && col.null_count() == col.len();
        if !(dt.is_primitive_numeric() || dt.is_null() || all_missing) {
            return Err(Error::NonNumericColumn {
                file: file.to_path_buf(),
                column: name,
                dtype: dt.to_string(),
            });
        }
        let values = col
            .cast(&DataType::Float64)
            .map_err(|e| polars_err(file, e))?;
        let ca = values.f64().map_err(|e| polars_err(file, e))?;
        let mut v = Vec::with_capacity(df.height());
        for (i, x) in ca.iter().enumerate() {
            let bad = |what: &str| Error::BadCell {
                file: file.to_path_buf(),
                row: first_row + i + 1,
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
        out.push((name, v));
    }
    Ok(out)
}

/// The `time_s` check, carried across blocks: every step within [`TIME_REL_TOL`] of the
/// first step, which must be positive.
#[derive(Debug, Default)]
struct TimeSteps {
    first_step: Option<f64>,
    prev: Option<f64>,
}

impl TimeSteps {
    /// Checks the times of the rows from 0-based data row `first_row` on.
    fn push(&mut self, file: &Path, t: &[f64], first_row: usize) -> Result<()> {
        for (i, &x) in t.iter().enumerate() {
            if let Some(prev) = self.prev {
                let step = x - prev;
                let dt = *self.first_step.get_or_insert(step);
                if dt.is_nan() || dt <= 0.0 || (step - dt).abs() > TIME_REL_TOL * dt {
                    return Err(Error::NonUniformTime {
                        file: file.to_path_buf(),
                        row: first_row + i + 1,
                        expected: dt,
                        got: step,
                        tolerance: TIME_REL_TOL,
                    });
                }
            }
            self.prev = Some(x);
        }
        Ok(())
    }
}

/// A CSV or Parquet recording, streamed in blocks.
pub struct TableSource {
    info: RecordingInfo,
    rows: Rows,
    /// The frame position of `time_s`, if the table has it.
    time_column: Option<usize>,
    /// The sensitivity of each channel, in block order.
    sensitivities: Vec<f64>,
    steps: TimeSteps,
    /// The first block, read and checked by `open`.
    pending: Option<SampleBlock>,
    /// The 0-based data row of the next frame.
    next_row: usize,
    block_samples: usize,
    done: bool,
    /// The most rows held in one frame so far (the reader holds one frame at a time).
    #[cfg(test)]
    max_frame_rows: usize,
}

impl TableSource {
    /// Opens a CSV (with header) or Parquet file, reading and checking its first block.
    pub fn open(path: &Path, format: Format, opts: &ReadOptions) -> Result<TableSource> {
        let file = || path.to_path_buf();
        let mut rows = Rows::open(path, format)?;
        let n_rows = rows.n_rows();
        let block_samples = opts.block_samples.max(1);
        let first = match rows.next_frame(block_samples)? {
            Some(df) if n_rows > 0 && df.height() > 0 => df,
            Some(_) if n_rows > 0 => return Err(rows_missing(path, 0, n_rows)),
            _ => return Err(Error::Empty { file: file() }),
        };
        let mut names = Vec::new();
        let mut channels = Vec::new();
        let mut time_column = None;
        let mut time = Vec::new();
        let part = rows.part_inferred(first.height());
        for (i, (name, v)) in frame_values(path, &first, 0, part)?.into_iter().enumerate() {
            if name == TIME_COLUMN {
                time_column = Some(i);
                time = v;
            } else {
                names.push(name);
                channels.push(v);
            }
        }
        opts.check_required(path, &names)?;
        if names.is_empty() {
            return Err(Error::Empty { file: file() });
        }
        let mut steps = TimeSteps::default();
        let (sample_rate_hz, rate_known) = match (time_column, opts.sample_rate_hz) {
            (Some(_), _) if n_rows >= 2 => {
                steps.push(path, &time, 0)?;
                // The mean step over the whole file, as from all the times at once.
                let rate = rows
                    .last_time()
                    .zip(time.first())
                    .map(|(last, first)| 1.0 / ((last - first) / (n_rows - 1) as f64))
                    .filter(|r| r.is_finite() && *r > 0.0);
                (rate.unwrap_or(f64::NAN), rate.is_some())
            }
            (_, Some(r)) => (r, true),
            _ => return Err(Error::NoTimebase { file: file() }),
        };
        let sensitivities: Vec<f64> = names.iter().map(|n| opts.sensitivity(n)).collect();
        calibrate(&mut channels, &sensitivities);
        let n_ch = names.len();
        let mut source = TableSource {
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
            rows,
            time_column,
            sensitivities,
            steps,
            next_row: first.height(),
            #[cfg(test)]
            max_frame_rows: first.height(),
            pending: Some(SampleBlock {
                first_index: 0,
                channels,
            }),
            block_samples,
            done: false,
        };
        if !rate_known {
            // The last time does not give a rate, so some row breaks the time column: report
            // that row's error, as reading the blocks would.
            while source.next_block()?.is_some() {}
            return Err(Error::Table {
                file: file(),
                message: format!(
                    "{TIME_COLUMN} from {} s over {n_rows} rows gives no positive sample rate",
                    time.first().copied().unwrap_or(f64::NAN)
                ),
            });
        }
        Ok(source)
    }

    fn step(&mut self) -> Result<Option<SampleBlock>> {
        if let Some(block) = self.pending.take() {
            return Ok(Some(block));
        }
        let file = &self.info.file;
        let Some(df) = self.rows.next_frame(self.block_samples)? else {
            let counted = self.rows.n_rows();
            if self.next_row != counted {
                return Err(rows_missing(file, self.next_row, counted));
            }
            return Ok(None);
        };
        #[cfg(test)]
        {
            self.max_frame_rows = self.max_frame_rows.max(df.height());
        }
        let first_row = self.next_row;
        let mut channels = Vec::with_capacity(self.info.channels.len());
        let part = self.rows.part_inferred(df.height());
        for (i, (_, v)) in frame_values(file, &df, first_row, part)?
            .into_iter()
            .enumerate()
        {
            if Some(i) == self.time_column {
                self.steps.push(file, &v, first_row)?;
            } else {
                channels.push(v);
            }
        }
        if channels.len() != self.info.channels.len() {
            return Err(Error::Table {
                file: file.clone(),
                message: format!(
                    "rows from data row {} hold {} channels, the first rows {}",
                    first_row + 1,
                    channels.len(),
                    self.info.channels.len()
                ),
            });
        }
        calibrate(&mut channels, &self.sensitivities);
        self.next_row += df.height();
        Ok(Some(SampleBlock {
            first_index: first_row as u64,
            channels,
        }))
    }
}

/// Divides each channel by its sensitivity.
fn calibrate(channels: &mut [Vec<f64>], sensitivities: &[f64]) {
    for (c, &s) in channels.iter_mut().zip(sensitivities) {
        if s != 1.0 {
            c.iter_mut().for_each(|x| *x /= s);
        }
    }
}

impl BlockSource for TableSource {
    fn info(&self) -> &RecordingInfo {
        &self.info
    }

    fn next_block(&mut self) -> Result<Option<SampleBlock>> {
        step_until_stopped(self, |s| &mut s.done, Self::step)
    }
}

#[cfg(test)]
mod tests;
