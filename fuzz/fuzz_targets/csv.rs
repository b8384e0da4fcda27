//! The csv reader on arbitrary bytes: a recording or an error naming the file, never a panic (but those
//! `ingest` contains and reports as errors, inside polars, as `ident` does), an abort or an allocation the file cannot justify.
#![no_main]

libfuzzer_sys::fuzz_target!(
    init: ident_fuzz::contain_reader_panics(),
    |data: &[u8]| ident_fuzz::read_recording(data, "csv")
);
