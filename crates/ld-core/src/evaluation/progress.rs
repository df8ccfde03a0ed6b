//! The progress curve: how close the partial canvas is to the photo after each checkpoint —
//! MAE (per channel, 0–255, lower is better), SSIM (higher is better) and PSNR (dB, higher is
//! better) — over the whole canvas and over the things' masks only, with the area under each
//! curve.
//!
//! The curve starts at the blank (white) canvas, fraction 0; the area is the trapezoid rule
//! over (fraction, value) from there to the last checkpoint. Over a mask, MAE and PSNR are
//! taken over the mask's pixels, SSIM is the mean of the SSIM windows centred on them.
//!
//! [`SubjectBackground`] is the MAE inside the things' masks (the subject) and outside them
//! (the background) at each checkpoint: whether the subject is painted at least as
//! faithfully as its background.

use serde::Serialize;

use crate::metrics::{SsimReference, mae, psnr, psnr_from_mse};

/// The three figures of one canvas against the photo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImageScore {
    pub mae: f64,
    pub ssim: f64,
    /// `null` in JSON when the canvas equals the photo (infinite).
    pub psnr: f64,
}

/// One point of a progress curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    /// Fraction of the plan's strokes drawn (0 for the blank canvas).
    pub fraction: f64,
    /// Strokes drawn.
    pub strokes: usize,
    #[serde(flatten)]
    pub score: ImageScore,
}

/// Area under each curve, fraction 0 → last checkpoint (trapezoid rule).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurveArea {
    pub mae: f64,
    pub ssim: f64,
    /// `null` when a PSNR on the curve is infinite.
    pub psnr: f64,
}

/// A progress curve.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProgressCurve {
    /// The blank canvas against the photo (fraction 0).
    pub blank: ImageScore,
    /// One point per checkpoint, in drawing order.
    pub points: Vec<CurvePoint>,
    pub area: CurveArea,
    /// `area.mae` over the area a canvas left blank throughout would have: below 1 the order
    /// approaches the photo sooner; the lower, the sooner.
    pub mae_area_over_blank: f64,
}

/// MAE inside and outside the things' masks after some strokes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SubjectPoint {
    pub fraction: f64,
    pub strokes: usize,
    pub subject_mae: f64,
    /// `null` when the things cover the whole canvas.
    pub background_mae: f64,
}

/// The subject / background MAE curve and its finished painting's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubjectBackground {
    /// One point per checkpoint, in drawing order.
    pub points: Vec<SubjectPoint>,
    /// The finished painting's MAE inside the things' masks.
    pub subject_mae: f64,
    /// The finished painting's MAE outside them.
    pub background_mae: f64,
}

/// Scores canvases against the photo, over the whole canvas and over an optional mask.
#[derive(Debug)]
pub struct Scorer<'a> {
    photo: &'a [u8],
    width_px: usize,
    reference: Option<SsimReference>,
    mask: Option<&'a [bool]>,
}

/// MAE and MSE over the pixels whose mask flag is `inside`; NaN when there are none.
fn masked_mae_mse(a: &[u8], b: &[u8], mask: &[bool], inside: bool) -> (f64, f64) {
    let (mut abs, mut sq, mut n) = (0u64, 0u64, 0u64);
    for ((pa, pb), &m) in a.chunks_exact(3).zip(b.chunks_exact(3)).zip(mask) {
        if m == inside {
            for (x, y) in pa.iter().zip(pb) {
                let d = u64::from(x.abs_diff(*y));
                abs += d;
                sq += d * d;
            }
            n += 3;
        }
    }
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    (abs as f64 / n as f64, sq as f64 / n as f64)
}

impl<'a> Scorer<'a> {
    /// A scorer against `photo` (RGB, `width_px × height_px`); `mask` (row-major, one flag a
    /// pixel) selects the pixels of the masked score.
    pub fn new(
        photo: &'a [u8],
        width_px: usize,
        height_px: usize,
        mask: Option<&'a [bool]>,
    ) -> Self {
        Self {
            photo,
            width_px,
            reference: SsimReference::new(photo, width_px, height_px),
            mask,
        }
    }

    /// The canvas's score over everything and, with a mask, over the mask.
    pub fn score(&self, canvas: &[u8]) -> (ImageScore, Option<ImageScore>) {
        let map = self.reference.as_ref().and_then(|r| r.map(canvas));
        let all = ImageScore {
            mae: mae(canvas, self.photo),
            ssim: map.as_ref().map_or(f64::NAN, |m| m.mean()),
            psnr: psnr(canvas, self.photo),
        };
        let masked = self.mask.map(|mask| {
            let (m_abs, m_sq) = masked_mae_mse(canvas, self.photo, mask, true);
            ImageScore {
                mae: m_abs,
                ssim: map
                    .as_ref()
                    .map_or(f64::NAN, |m| m.masked_mean(mask, self.width_px)),
                psnr: if m_sq.is_nan() {
                    f64::NAN
                } else {
                    psnr_from_mse(m_sq)
                },
            }
        });
        (all, masked)
    }
}

impl Scorer<'_> {
    /// The canvas's MAE outside the mask (`None` without a mask; NaN when the mask covers
    /// everything).
    pub fn background_mae(&self, canvas: &[u8]) -> Option<f64> {
        self.mask
            .map(|mask| masked_mae_mse(canvas, self.photo, mask, false).0)
    }
}

fn trapezoid(points: &[(f64, f64)]) -> f64 {
    points
        .windows(2)
        .map(|w| (w[1].0 - w[0].0) * (w[0].1 + w[1].1) / 2.0)
        .sum()
}

impl ProgressCurve {
    /// The curve through `points` (ascending fractions) from the `blank` canvas's score.
    pub fn new(blank: ImageScore, points: Vec<CurvePoint>) -> Self {
        let series = |f: fn(&ImageScore) -> f64| -> f64 {
            let mut v = vec![(0.0, f(&blank))];
            v.extend(points.iter().map(|p| (p.fraction, f(&p.score))));
            if v.iter().all(|(_, y)| y.is_finite()) {
                trapezoid(&v)
            } else {
                f64::NAN
            }
        };
        let area = CurveArea {
            mae: series(|s| s.mae),
            ssim: series(|s| s.ssim),
            psnr: series(|s| s.psnr),
        };
        let span = points.last().map_or(0.0, |p| p.fraction);
        let mae_area_over_blank = area.mae / (blank.mae * span);
        Self {
            blank,
            points,
            area,
            mae_area_over_blank,
        }
    }

    /// The point at `strokes` drawn, if it is a checkpoint.
    pub fn at_strokes(&self, strokes: usize) -> Option<&CurvePoint> {
        self.points.iter().find(|p| p.strokes == strokes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_canvases_score_perfectly_and_the_area_is_the_trapezoid() {
        let photo: Vec<u8> = (0..16 * 12 * 3).map(|i| (i * 37 % 256) as u8).collect();
        let mask: Vec<bool> = (0..16 * 12).map(|i| i % 16 < 8).collect();
        let scorer = Scorer::new(&photo, 16, 12, Some(&mask));
        let (all, masked) = scorer.score(&photo);
        let masked = masked.unwrap();
        for s in [all, masked] {
            assert_eq!(s.mae, 0.0);
            assert!((s.ssim - 1.0).abs() < 1e-12, "{s:?}");
            assert_eq!(s.psnr, f64::INFINITY);
        }
        // Half the masked area wrong by 10 everywhere: MAE 10 over the mask only.
        let mut off = photo.clone();
        for (i, px) in off.chunks_exact_mut(3).enumerate() {
            if i % 16 < 8 {
                px.iter_mut().for_each(|v| *v = v.wrapping_add(10));
            }
        }
        let (all, masked) = scorer.score(&off);
        assert!(all.mae > 0.0 && all.mae < masked.unwrap().mae);
        assert_eq!(scorer.background_mae(&off), Some(0.0));
        assert_eq!(Scorer::new(&photo, 16, 12, None).background_mae(&off), None);

        let s = |mae| ImageScore {
            mae,
            ssim: 0.5,
            psnr: 20.0,
        };
        let curve = ProgressCurve::new(
            s(100.0),
            vec![
                CurvePoint {
                    fraction: 0.5,
                    strokes: 5,
                    score: s(50.0),
                },
                CurvePoint {
                    fraction: 1.0,
                    strokes: 10,
                    score: s(0.0),
                },
            ],
        );
        assert!((curve.area.mae - (0.5 * 75.0 + 0.5 * 25.0)).abs() < 1e-12);
        assert!((curve.area.ssim - 0.5).abs() < 1e-12);
        assert!((curve.mae_area_over_blank - 0.5).abs() < 1e-12);
        assert_eq!(curve.at_strokes(5).map(|p| p.fraction), Some(0.5));
    }
}
