//! Checking a photo before the perception sidecar reads it: that it is an image at all, that
//! its declared size is within the pixel budget (read from the header, before any pixel is
//! decoded: a PNG decompression bomb never inflates), and, for the formats this crate
//! decodes (PNG, JPEG, GIF), that it decodes whole.

use std::path::Path;

use image::{ImageFormat, ImageReader};

use crate::error::{CoreError, Result};
use crate::limits::{Limits, MIN_PHOTO_SIDE_PX};

/// What the check found out about a photo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhotoInfo {
    pub width_px: u32,
    pub height_px: u32,
    /// The format guessed from the content; `None` when only the sidecar can tell.
    pub format: Option<ImageFormat>,
    /// Whether the pixels were decoded here (PNG, JPEG, GIF) or left to the sidecar.
    pub decoded: bool,
}

/// Checks the photo at `path` against `limits`; the error names the file and the problem.
pub fn check_photo(path: &Path, limits: &Limits) -> Result<PhotoInfo> {
    let bad = |reason: String| CoreError::PhotoInvalid {
        path: path.to_path_buf(),
        reason,
    };
    let len = std::fs::metadata(path)
        .map_err(|e| bad(e.to_string()))?
        .len();
    if len == 0 {
        return Err(bad("is empty (0 bytes)".into()));
    }
    let open = || -> Result<ImageReader<std::io::BufReader<std::fs::File>>> {
        ImageReader::open(path)
            .and_then(ImageReader::with_guessed_format)
            .map_err(|e| bad(e.to_string()))
    };
    let Some(format) = open()?.format() else {
        return Err(bad("is not an image (unrecognised content)".into()));
    };
    let decodable = matches!(
        format,
        ImageFormat::Png | ImageFormat::Jpeg | ImageFormat::Gif
    );
    if !decodable {
        // A format the sidecar reads but this crate does not decode: the sidecar checks it.
        return Ok(PhotoInfo {
            width_px: 0,
            height_px: 0,
            format: Some(format),
            decoded: false,
        });
    }
    let (width_px, height_px) = open()?.into_dimensions().map_err(|e| {
        bad(format!(
            "is not a readable {} image ({e})",
            format.extensions_str().first().copied().unwrap_or("?")
        ))
    })?;
    limits
        .check_pixels(u64::from(height_px), u64::from(width_px))
        .map_err(|e| bad(format!("is {e}")))?;
    if width_px < MIN_PHOTO_SIDE_PX || height_px < MIN_PHOTO_SIDE_PX {
        return Err(bad(format!(
            "is {width_px} x {height_px} px; a photo needs at least {MIN_PHOTO_SIDE_PX} px a side"
        )));
    }
    let mut reader = open()?;
    let mut decode_limits = image::Limits::default();
    decode_limits.max_image_width = Some(width_px);
    decode_limits.max_image_height = Some(height_px);
    // RGBA at 16 bits a channel, the widest of these formats, plus the decoder's working room.
    decode_limits.max_alloc = Some(limits.max_pixels.saturating_mul(8).saturating_add(64 << 20));
    reader.limits(decode_limits);
    reader
        .decode()
        .map_err(|e| bad(format!("cannot be decoded, truncated or corrupt ({e})")))?;
    Ok(PhotoInfo {
        width_px,
        height_px,
        format: Some(format),
        decoded: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_pixel(w, h, image::Rgb([10, 20, 30]));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn photos_within_the_budget_pass_and_others_name_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        std::fs::write(&p, png(20, 10)).unwrap();
        let info = check_photo(&p, &Limits::default()).unwrap();
        assert_eq!(
            (info.width_px, info.height_px, info.decoded),
            (20, 10, true)
        );
        let e = check_photo(&p, &Limits::with_max_pixels(199)).unwrap_err();
        assert!(
            e.to_string().contains("over the pixel budget of 199"),
            "{e}"
        );
        let bytes = png(20, 10);
        std::fs::write(&p, &bytes[..bytes.len() - 20]).unwrap();
        let e = check_photo(&p, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("truncated or corrupt"), "{e}");
        std::fs::write(&p, png(1, 1)).unwrap();
        let e = check_photo(&p, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("at least 8 px"), "{e}");
        std::fs::write(&p, b"hello").unwrap();
        let e = check_photo(&p, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("not a readable png image"), "{e}");
        let text = dir.path().join("a.bin");
        std::fs::write(&text, b"hello").unwrap();
        let e = check_photo(&text, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("not an image"), "{e}");
        std::fs::write(&p, b"").unwrap();
        let e = check_photo(&p, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("empty"), "{e}");
    }
}
