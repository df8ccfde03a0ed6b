//! The error of a painting against the photo it paints — the quantity fitted strokes lower —
//! kept per pixel, and its change when a colour is laid over a footprint, computed over the
//! footprint's pixels only.
//!
//! The error of a pixel is the sum over its channels of |canvas − photo|: the painting's MAE
//! (the figure `ld-cli plan` reports) times three times the pixel count.

use crate::footprint::{Footprint, blend};
use crate::render::RgbImage;

/// Error of one pixel: Σ over channels of |canvas − photo|.
#[inline]
pub fn pixel_error(canvas: &[u8], photo: &[u8]) -> u32 {
    u32::from(canvas[0].abs_diff(photo[0]))
        + u32::from(canvas[1].abs_diff(photo[1]))
        + u32::from(canvas[2].abs_diff(photo[2]))
}

/// Total error of an image against the photo.
pub fn total_error(image: &[u8], photo: &[u8]) -> u64 {
    image
        .chunks_exact(3)
        .zip(photo.chunks_exact(3))
        .map(|(c, p)| u64::from(pixel_error(c, p)))
        .sum()
}

/// A canvas painted stroke on stroke over a photo, with its error.
#[derive(Debug, Clone)]
pub struct ErrorCanvas<'a> {
    pub image: RgbImage,
    photo: &'a [u8],
    total: u64,
}

impl<'a> ErrorCanvas<'a> {
    /// A white canvas over `photo` (RGB bytes, `width × height`).
    pub fn white(photo: &'a [u8], width_px: usize, height_px: usize) -> Self {
        Self::on_paper(photo, (width_px, height_px), [255; 3])
    }

    /// A canvas of the paper's colour over `photo`.
    pub fn on_paper(
        photo: &'a [u8],
        (width_px, height_px): (usize, usize),
        paper: [u8; 3],
    ) -> Self {
        let image = RgbImage::filled(width_px, height_px, paper);
        let total = total_error(&image.data, photo);
        Self {
            image,
            photo,
            total,
        }
    }

    /// The photo being painted.
    pub fn photo(&self) -> &'a [u8] {
        self.photo
    }

    /// Total error of the canvas.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Error of pixel `i`.
    pub fn error_at(&self, i: usize) -> u32 {
        pixel_error(
            &self.image.data[i * 3..i * 3 + 3],
            &self.photo[i * 3..i * 3 + 3],
        )
    }

    /// How the total error would change if each colour of `colors` were laid over `fp`
    /// (negative: the painting gets closer to the photo). One pass over the footprint.
    pub fn deltas(&self, fp: &Footprint, colors: &[[u8; 3]], out: &mut Vec<i64>) {
        out.clear();
        out.resize(colors.len(), 0);
        for (i, a) in fp.iter() {
            let dst = &self.image.data[i * 3..i * 3 + 3];
            let ph = &self.photo[i * 3..i * 3 + 3];
            let before = pixel_error(dst, ph) as i32;
            for (d, c) in out.iter_mut().zip(colors) {
                let after = if a == 255 {
                    pixel_error(c, ph)
                } else {
                    u32::from(blend(dst[0], c[0], a).abs_diff(ph[0]))
                        + u32::from(blend(dst[1], c[1], a).abs_diff(ph[1]))
                        + u32::from(blend(dst[2], c[2], a).abs_diff(ph[2]))
                };
                *d += i64::from(after as i32 - before);
            }
        }
    }

    /// Lays `rgb` over `fp` and returns the change of the total error.
    pub fn paint(&mut self, fp: &Footprint, rgb: [u8; 3]) -> i64 {
        let mut delta = 0i64;
        for (i, a) in fp.iter() {
            let before = self.error_at(i);
            let px = &mut self.image.data[i * 3..i * 3 + 3];
            for c in 0..3 {
                px[c] = blend(px[c], rgb[c], a);
            }
            delta += i64::from(self.error_at(i)) - i64::from(before);
        }
        self.total = self.total.wrapping_add_signed(delta);
        delta
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_predict_what_painting_does() {
        let (w, h) = (40, 30);
        let photo: Vec<u8> = (0..w * h * 3).map(|i| (i * 31 % 256) as u8).collect();
        let mut canvas = ErrorCanvas::white(&photo, w, h);
        assert_eq!(canvas.total(), total_error(&canvas.image.data, &photo));
        let colors = [[10, 200, 30], [255, 255, 255], [90, 90, 90]];
        let mut d = Vec::new();
        for (k, pts) in [
            vec![[5.0, 5.0], [30.0, 20.0]],
            vec![[20.0, 2.0], [21.0, 28.0], [35.0, 29.0]],
            vec![[12.3, 14.7]],
        ]
        .into_iter()
        .enumerate()
        {
            let fp = Footprint::of(&pts, 6.0, w, h);
            canvas.deltas(&fp, &colors, &mut d);
            let mut trial = canvas.clone();
            let got = trial.paint(&fp, colors[k]);
            assert_eq!(got, d[k]);
            assert_eq!(trial.total(), total_error(&trial.image.data, &photo));
            canvas = trial;
        }
        // White over white changes nothing.
        let fp = Footprint::of(&[[1.0, 1.0]], 6.0, w, h);
        let white = ErrorCanvas::white(&photo, w, h);
        white.deltas(&fp, &[[255, 255, 255]], &mut d);
        assert_eq!(d, vec![0]);
    }
}
