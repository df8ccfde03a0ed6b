//! The cell.toml parser and its checks on arbitrary text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(cell) = ld_kin::Cell::from_toml_str(text) {
            let _ = ld_kin::Placement::new(&cell);
        }
    }
});
