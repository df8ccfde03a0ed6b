//! A fake perception sidecar for the tests that plan a photo without Python.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

/// A fake interpreter (a shell script given as `--python`): `python -m ldcore.perception
/// PHOTO -o SCENE ...` runs `body` with the scene path in `$out`.
pub fn fake_sidecar(dir: &Path, body: &str) -> PathBuf {
    fake_interpreter(
        dir,
        &format!(
            "#!/bin/sh\nout=\"\"\nwhile [ $# -gt 0 ]; do\n  if [ \"$1\" = \"-o\" ]; then out=\"$2\"; fi\n  shift\ndone\n{body}\n"
        ),
    )
}

/// `dir/fake-python`, an executable holding `script`.
pub fn fake_interpreter(dir: &Path, script: &str) -> PathBuf {
    let p = dir.join("fake-python");
    std::fs::write(&p, script).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    p
}

/// A small plain photo, `dir/photo.png`.
pub fn photo(dir: &Path) -> PathBuf {
    let p = dir.join("photo.png");
    image::RgbImage::from_pixel(32, 24, image::Rgb([200, 100, 50]))
        .save(&p)
        .unwrap();
    p
}
