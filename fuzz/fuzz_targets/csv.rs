//! The csv reader on arbitrary bytes: a recording or an error naming the file, never a panic,
//! an abort or an allocation the file cannot justify.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ident_fuzz::read_recording(data, "csv"));
