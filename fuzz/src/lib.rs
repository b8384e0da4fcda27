//! What the recording fuzz targets share.

/// Reads `data` as a recording file with extension `ext` (`mcap`, `csv`, `parquet`) through
/// the reader API, to the end: a recording or an error, whatever the bytes.
pub fn read_recording(data: &[u8], ext: &str) {
    let path = std::env::temp_dir().join(format!("ident-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&path, data).expect("the fuzz input is written");
    let opts = ingest::ReadOptions {
        sample_rate_hz: Some(1000.0),
        ..ingest::ReadOptions::default()
    };
    if let Ok(mut source) = ingest::open_recording(&path, &opts) {
        let _ = ingest::collect(source.as_mut());
    }
}
