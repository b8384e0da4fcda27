//! A simulation spec on arbitrary bytes: a validated spec or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("ident-fuzz-{}.toml", std::process::id()));
    std::fs::write(&path, data).expect("the fuzz input is written");
    let _ = ingest::SimulationSpec::load(&path);
});
