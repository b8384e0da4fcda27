//! `summary.json` as `ident compare` reads it, on arbitrary text: a summary or an error, never
//! a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = reports::Summary::from_json(text);
    }
});
