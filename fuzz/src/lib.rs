//! What the recording fuzz targets share.

/// Leaves unreported the panics `ingest` contains (inside polars: it turns them into errors
/// naming the file, as `ident` does) and hands every other one to the fuzzer's hook, for which
/// any panic is a crash. Called from a target's `init`, after libFuzzer installed its hook.
pub fn contain_reader_panics() {
    ingest::hook_uncontained_panics(std::panic::take_hook());
}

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
