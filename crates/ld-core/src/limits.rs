//! The limits every reader checks before it allocates, and their defaults: one place for the
//! pixel budget, the plan sizes and the file sizes, so that no file a user is sent can make a
//! reader allocate more than these bounds allow (see the README's "Limits" section).
//!
//! Readers take a [`Limits`]; the CLI raises [`Limits::max_pixels`] with `--max-pixels`.

use std::io::Read;
use std::path::Path;

/// The default pixel budget: 64 megapixels (H × W of an image, a scene or a plan's canvas).
pub const DEFAULT_MAX_PIXELS: u64 = 64_000_000;
/// The default largest number of listed segments in a scene (`segment_id`'s S).
pub const DEFAULT_MAX_SEGMENTS: u64 = 1_000_000;
/// The default largest number of strokes in a plan read from a file.
pub const DEFAULT_MAX_STROKES: u64 = 1_000_000;
/// The default largest number of points, over all strokes, in a plan read from a file.
pub const DEFAULT_MAX_POINTS: u64 = 50_000_000;
/// The default largest plan file (`plan.mcap`, `plan.json`), in bytes: 1 GiB.
pub const DEFAULT_MAX_PLAN_BYTES: u64 = 1 << 30;
/// The default largest `meta_json` of a scene and largest configuration file (`cell.toml`, a
/// G-code profile), in bytes: 16 MiB.
pub const DEFAULT_MAX_TEXT_BYTES: u64 = 16 << 20;
/// The largest `.npy` header inside a `scene.npz` (NumPy writes well under 1 KiB).
pub const MAX_NPY_HEADER_BYTES: u64 = 64 << 10;
/// The smallest side of a photo, in pixels: below this the perception backends and the seed
/// grid have nothing to work with.
pub const MIN_PHOTO_SIDE_PX: u32 = 8;

/// What a reader may accept. [`Limits::default`] holds the defaults above.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Pixel budget: H × W of a photo, a scene's arrays, a plan's canvas.
    pub max_pixels: u64,
    /// Listed segments of a scene.
    pub max_segments: u64,
    /// Strokes of a plan.
    pub max_strokes: u64,
    /// Points of a plan, over all its strokes.
    pub max_points: u64,
    /// Bytes of a plan file.
    pub max_plan_bytes: u64,
    /// Bytes of a scene's `meta_json` and of a configuration file.
    pub max_text_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_pixels: DEFAULT_MAX_PIXELS,
            max_segments: DEFAULT_MAX_SEGMENTS,
            max_strokes: DEFAULT_MAX_STROKES,
            max_points: DEFAULT_MAX_POINTS,
            max_plan_bytes: DEFAULT_MAX_PLAN_BYTES,
            max_text_bytes: DEFAULT_MAX_TEXT_BYTES,
        }
    }
}

impl Limits {
    /// The default limits with another pixel budget.
    pub fn with_max_pixels(max_pixels: u64) -> Self {
        Self {
            max_pixels,
            ..Self::default()
        }
    }

    /// Checks `height × width` against the pixel budget; the error says what to raise.
    pub fn check_pixels(&self, height: u64, width: u64) -> Result<(), String> {
        match height.checked_mul(width) {
            Some(n) if n <= self.max_pixels => Ok(()),
            n => Err(format!(
                "{height} x {width} = {} pixels is over the pixel budget of {} (raise --max-pixels)",
                n.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string()),
                self.max_pixels
            )),
        }
    }
}

/// `count` against `limit`, naming `what`: the error of every count limit.
pub fn check_count(what: &str, count: u64, limit: u64) -> Result<(), String> {
    if count <= limit {
        Ok(())
    } else {
        Err(format!("{count} {what} is over the limit of {limit}"))
    }
}

/// The number of elements of `shape`, or `None` when the product overflows.
pub fn element_count(shape: &[usize]) -> Option<u64> {
    shape
        .iter()
        .try_fold(1u64, |n, &d| n.checked_mul(u64::try_from(d).ok()?))
}

/// Reads a whole file of at most `max_bytes`, checking its size before reading and reading no
/// more than the limit even if the file grows meanwhile.
pub fn read_file_bounded(path: &Path, max_bytes: u64) -> std::io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    let too_big = |n: u64| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("the file is {n} bytes, over the limit of {max_bytes} bytes"),
        )
    };
    if len > max_bytes {
        return Err(too_big(len));
    }
    let mut bytes = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max_bytes {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads a UTF-8 text file of at most `max_bytes` (a `cell.toml`, a profile).
pub fn read_text_bounded(path: &Path, max_bytes: u64) -> std::io::Result<String> {
    let bytes = read_file_bounded(path, max_bytes)?;
    String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text ({e})"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pixel_budget_counts_without_overflow() {
        let l = Limits::with_max_pixels(100);
        assert!(l.check_pixels(10, 10).is_ok());
        assert!(l.check_pixels(10, 11).unwrap_err().contains("110 pixels"));
        let huge = l.check_pixels(u64::MAX, 2).unwrap_err();
        assert!(huge.contains("more than 2^64"), "{huge}");
        assert_eq!(element_count(&[200_000, 200_000]), Some(40_000_000_000));
        assert_eq!(element_count(&[usize::MAX, 2]), None);
        assert_eq!(element_count(&[]), Some(1));
    }

    #[test]
    fn bounded_reads_refuse_files_over_the_limit() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.toml");
        std::fs::write(&p, "x = 1\n").unwrap();
        assert_eq!(read_text_bounded(&p, 6).unwrap(), "x = 1\n");
        let e = read_text_bounded(&p, 5).unwrap_err().to_string();
        assert!(e.contains("6 bytes, over the limit of 5"), "{e}");
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert!(
            read_text_bounded(&p, 5)
                .unwrap_err()
                .to_string()
                .contains("UTF-8")
        );
    }
}
