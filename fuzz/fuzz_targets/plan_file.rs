//! The plan reader (plan.mcap by its magic, plan.json otherwise) on arbitrary bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let limits = ld_core::Limits::default();
    let _ = ld_core::plan_io::plan_from_bytes_within(data, Path::new("plan.json"), &limits);
    let _ = ld_core::plan_io::plan_from_bytes_within(data, Path::new("plan.mcap"), &limits);
});
