use std::io::Cursor;
use std::path::Path;

use polars::prelude::*;

use crate::{Error, Exporter};

const FILE: &str = "frf.parquet";

/// One FRF curve: a channel in one band (a run name, or `stitched`).
///
/// All columns have the length of `f_hz`. `re` and `im` are the real and imaginary parts of H1
/// (output over input, in the calibrated units of each channel); `rel_err` is the normalised
/// random error of |H1|.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrfCurve {
    /// The output channel.
    pub channel: String,
    /// The run name, or `stitched`.
    pub band: String,
    /// Frequency lines, Hz.
    pub f_hz: Vec<f64>,
    /// Real part of H.
    pub re: Vec<f64>,
    /// Imaginary part of H.
    pub im: Vec<f64>,
    /// Ordinary coherence γ², in [0, 1].
    pub coherence: Vec<f64>,
    /// Normalised random error of |H|.
    pub rel_err: Vec<f64>,
}

/// Every FRF curve of an analysis, in the order they are written.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrfTable {
    /// The curves.
    pub curves: Vec<FrfCurve>,
}

/// `frf.parquet`: one row per line, columns `channel, band, f_hz, re, im, coherence, rel_err`.
pub struct ParquetFrf<'a> {
    table: &'a FrfTable,
}

impl<'a> ParquetFrf<'a> {
    /// The exporter of `table`.
    pub fn new(table: &'a FrfTable) -> Self {
        ParquetFrf { table }
    }

    fn frame(&self) -> Result<DataFrame, Error> {
        let rows: usize = self.table.curves.iter().map(|c| c.f_hz.len()).sum();
        let mut channel = Vec::with_capacity(rows);
        let mut band = Vec::with_capacity(rows);
        let mut cols: [Vec<f64>; 5] = std::array::from_fn(|_| Vec::with_capacity(rows));
        for curve in &self.table.curves {
            let n = curve.f_hz.len();
            let parts: [(&'static str, &[f64]); 5] = [
                ("f_hz", &curve.f_hz),
                ("re", &curve.re),
                ("im", &curve.im),
                ("coherence", &curve.coherence),
                ("rel_err", &curve.rel_err),
            ];
            for (dst, (column, values)) in cols.iter_mut().zip(parts) {
                if values.len() != n {
                    return Err(Error::ColumnLength {
                        file: FILE.into(),
                        channel: curve.channel.clone(),
                        band: curve.band.clone(),
                        column,
                        expected: n,
                        got: values.len(),
                    });
                }
                dst.extend_from_slice(values);
            }
            channel.extend(std::iter::repeat_n(curve.channel.as_str(), n));
            band.extend(std::iter::repeat_n(curve.band.as_str(), n));
        }
        let [f_hz, re, im, coherence, rel_err] = cols;
        let columns = vec![
            Column::new("channel".into(), channel),
            Column::new("band".into(), band),
            Column::new("f_hz".into(), f_hz),
            Column::new("re".into(), re),
            Column::new("im".into(), im),
            Column::new("coherence".into(), coherence),
            Column::new("rel_err".into(), rel_err),
        ];
        DataFrame::new(rows, columns).map_err(|e| serialize_error(&e))
    }
}

fn serialize_error(e: &PolarsError) -> Error {
    Error::Serialize {
        file: FILE.into(),
        message: e.to_string(),
    }
}

impl Exporter for ParquetFrf<'_> {
    fn file_name(&self) -> &str {
        FILE
    }

    fn serialize(&self) -> Result<Vec<u8>, Error> {
        let mut df = self.frame()?;
        let mut buf = Cursor::new(Vec::new());
        // One thread: the table is small (a few thousand rows per channel), and polars' pool
        // would start its threads (and fault in their memory) for it.
        ParquetWriter::new(&mut buf)
            .set_parallel(false)
            .finish(&mut df)
            .map_err(|e| serialize_error(&e))?;
        Ok(buf.into_inner())
    }
}

/// Reads an `frf.parquet` file back into curves (rows grouped by consecutive channel and band).
pub fn read_frf_parquet(path: &Path) -> Result<FrfTable, Error> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        action: "reading frf.parquet",
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let bad = |e: PolarsError| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            e.to_string(),
        ))
    };
    let df = ParquetReader::new(file).finish().map_err(bad)?;
    let text = |name: &str| -> Result<Vec<String>, Error> {
        let col = df.column(name).map_err(bad)?.str().map_err(bad)?;
        Ok(col
            .iter()
            .map(|v| v.unwrap_or_default().to_string())
            .collect())
    };
    let num = |name: &str| -> Result<Vec<f64>, Error> {
        let col = df.column(name).map_err(bad)?.f64().map_err(bad)?;
        Ok(col.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
    };
    let (channel, band) = (text("channel")?, text("band")?);
    let cols = [
        num("f_hz")?,
        num("re")?,
        num("im")?,
        num("coherence")?,
        num("rel_err")?,
    ];
    let mut table = FrfTable::default();
    for i in 0..channel.len() {
        let start_new = table
            .curves
            .last()
            .is_none_or(|c: &FrfCurve| c.channel != channel[i] || c.band != band[i]);
        if start_new {
            table.curves.push(FrfCurve {
                channel: channel[i].clone(),
                band: band[i].clone(),
                ..Default::default()
            });
        }
        let c = table.curves.last_mut().expect("a curve was just pushed");
        c.f_hz.push(cols[0][i]);
        c.re.push(cols[1][i]);
        c.im.push(cols[2][i]);
        c.coherence.push(cols[3][i]);
        c.rel_err.push(cols[4][i]);
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(channel: &str, band: &str, n: usize) -> FrfCurve {
        let f: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 * 0.5).collect();
        FrfCurve {
            channel: channel.into(),
            band: band.into(),
            re: f.iter().map(|x| 1.0 / x).collect(),
            im: f.iter().map(|x| -0.1 * x).collect(),
            coherence: f.iter().map(|x| 1.0 - 0.001 * x).collect(),
            rel_err: f.iter().map(|x| 0.01 * x).collect(),
            f_hz: f,
        }
    }

    #[test]
    fn round_trip_is_exact() {
        let table = FrfTable {
            curves: vec![
                curve("disk1", "chirp-low", 7),
                curve("disk1", "stitched", 5),
                curve("disk2", "stitched", 3),
            ],
        };
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join(FILE);
        std::fs::write(&path, ParquetFrf::new(&table).serialize().unwrap()).unwrap();
        assert_eq!(read_frf_parquet(&path).unwrap(), table);
    }

    #[test]
    fn ragged_columns_are_refused_with_the_column_named() {
        let mut bad = curve("disk1", "stitched", 4);
        bad.coherence.pop();
        let table = FrfTable { curves: vec![bad] };
        let err = ParquetFrf::new(&table).serialize().unwrap_err().to_string();
        assert!(
            err.contains("coherence") && err.contains("disk1/stitched"),
            "{err}"
        );
    }
}
