//! The scene.npz reader on arbitrary bytes: an error or a scene, never a panic, never more
//! memory than the limits allow (libFuzzer's -rss_limit_mb / -malloc_limit_mb catch that).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let limits = ld_core::Limits::with_max_pixels(1 << 20);
    let _ = ld_core::Scene::read_npz_from(std::io::Cursor::new(data), &limits);
});
