//! The error of a painting against the photo it paints — the quantity fitted strokes lower —
//! kept per pixel, and its change when a colour is laid over a footprint, computed over the
//! footprint's pixels only.
//!
//! The error of a pixel is the sum over its channels of |canvas − photo|: the painting's MAE
//! (the figure `ld-cli plan` reports) times three times the pixel count. Fitting and
//! refinement may weigh each pixel's error by its importance ([`ErrorWeights`], from
//! [`crate::importance`]): without weights every pixel counts once, the paper's error.

use crate::footprint::{Footprint, blend};
use crate::render::RgbImage;

/// Error of one pixel: Σ over channels of |canvas − photo|.
#[inline]
pub fn pixel_error(canvas: &[u8], photo: &[u8]) -> u32 {
    u32::from(canvas[0].abs_diff(photo[0]))
        + u32::from(canvas[1].abs_diff(photo[1]))
        + u32::from(canvas[2].abs_diff(photo[2]))
}

/// Whole-number multipliers of each pixel's error (row-major, one per pixel), or none: every
/// pixel counts once.
#[derive(Debug, Clone, Copy, Default)]
pub struct ErrorWeights<'a>(pub Option<&'a [u32]>);

impl ErrorWeights<'_> {
    /// Pixel `i`'s multiplier (1 without weights).
    #[inline]
    pub fn at(&self, i: usize) -> u32 {
        self.0.map_or(1, |w| w[i])
    }

    /// Pixel `i`'s error `e`, weighted.
    #[inline]
    pub fn of(&self, i: usize, e: u32) -> i64 {
        i64::from(e) * i64::from(self.at(i))
    }
}

/// Total error of an image against the photo.
pub fn total_error(image: &[u8], photo: &[u8]) -> u64 {
    image
        .chunks_exact(3)
        .zip(photo.chunks_exact(3))
        .map(|(c, p)| u64::from(pixel_error(c, p)))
        .sum()
}

/// A canvas painted stroke on stroke over a photo, with its (weighted) error.
#[derive(Debug, Clone)]
pub struct ErrorCanvas<'a> {
    pub image: RgbImage,
    photo: &'a [u8],
    weights: ErrorWeights<'a>,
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
            weights: ErrorWeights(None),
            total,
        }
    }

    /// The same canvas with each pixel's error weighted by `weights` (one per pixel; `None`:
    /// every pixel counts once).
    pub fn weighted(self, weights: Option<&'a [u32]>) -> Self {
        let weights = ErrorWeights(weights);
        let total = (0..self.photo.len() / 3)
            .map(|i| weights.of(i, self.error_at(i)) as u64)
            .sum();
        Self {
            weights,
            total,
            ..self
        }
    }

    /// The photo being painted.
    pub fn photo(&self) -> &'a [u8] {
        self.photo
    }

    /// Total (weighted) error of the canvas.
    pub fn total(&self) -> u64 {
        self.total
    }

    /// Error of pixel `i`, weighted.
    pub fn weighted_error_at(&self, i: usize) -> u32 {
        self.error_at(i).saturating_mul(self.weights.at(i))
    }

    /// Error of pixel `i`.
    pub fn error_at(&self, i: usize) -> u32 {
        pixel_error(
            &self.image.data[i * 3..i * 3 + 3],
            &self.photo[i * 3..i * 3 + 3],
        )
    }

    /// How the total (weighted) error would change if each colour of `colors` were laid over `fp`
    /// (negative: the painting gets closer to the photo). One pass over the footprint.
    pub fn deltas(&self, fp: &Footprint, colors: &[[u8; 3]], out: &mut Vec<i64>) {
        out.clear();
        out.resize(colors.len(), 0);
        for (i, a) in fp.iter() {
            let dst = &self.image.data[i * 3..i * 3 + 3];
            let ph = &self.photo[i * 3..i * 3 + 3];
            let before = pixel_error(dst, ph) as i32;
            let w = i64::from(self.weights.at(i));
            for (d, c) in out.iter_mut().zip(colors) {
                let after = if a == 255 {
                    pixel_error(c, ph)
                } else {
                    u32::from(blend(dst[0], c[0], a).abs_diff(ph[0]))
                        + u32::from(blend(dst[1], c[1], a).abs_diff(ph[1]))
                        + u32::from(blend(dst[2], c[2], a).abs_diff(ph[2]))
                };
                *d += i64::from(after as i32 - before) * w;
            }
        }
    }

    /// Lays `rgb` over `fp` and returns the change of the total (weighted) error.
    pub fn paint(&mut self, fp: &Footprint, rgb: [u8; 3]) -> i64 {
        let mut delta = 0i64;
        for (i, a) in fp.iter() {
            let before = self.error_at(i);
            let px = &mut self.image.data[i * 3..i * 3 + 3];
            for c in 0..3 {
                px[c] = blend(px[c], rgb[c], a);
            }
            delta += self.weights.of(i, self.error_at(i)) - self.weights.of(i, before);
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

    #[test]
    fn weighted_deltas_weigh_each_pixel_as_the_total_does() {
        let (w, h) = (40, 30);
        let photo: Vec<u8> = (0..w * h * 3).map(|i| (i * 31 % 256) as u8).collect();
        let weights: Vec<u32> = (0..w * h)
            .map(|i| if i % w < 20 { 24 } else { 16 })
            .collect();
        let weighted_total = |image: &[u8]| -> u64 {
            (0..w * h)
                .map(|i| {
                    u64::from(pixel_error(
                        &image[i * 3..i * 3 + 3],
                        &photo[i * 3..i * 3 + 3],
                    )) * u64::from(weights[i])
                })
                .sum()
        };
        let mut canvas = ErrorCanvas::white(&photo, w, h).weighted(Some(&weights));
        assert_eq!(canvas.total(), weighted_total(&canvas.image.data));
        let colors = [[10, 200, 30], [90, 90, 90]];
        let mut d = Vec::new();
        for (k, pts) in [vec![[5.0, 5.0], [30.0, 20.0]], vec![[12.3, 14.7]]]
            .into_iter()
            .enumerate()
        {
            let fp = Footprint::of(&pts, 6.0, w, h);
            canvas.deltas(&fp, &colors, &mut d);
            let mut trial = canvas.clone();
            assert_eq!(trial.paint(&fp, colors[k]), d[k]);
            assert_eq!(trial.total(), weighted_total(&trial.image.data));
            canvas = trial;
        }
        let i = 3 * w + 2;
        assert_eq!(canvas.weighted_error_at(i), canvas.error_at(i) * 24);
    }
}
