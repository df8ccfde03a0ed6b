//! Silhouette first: does the order draw the things' outlines before their insides?
//!
//! The *boundary band* of the things is every pixel of a thing within `band_px` of its
//! outline: a pixel p of thing T is in the band when some outline pixel q of T — a pixel of T
//! with a 4-neighbour of another segment — lies at Euclidean distance |p − q| < `band_px`
//! (q itself at 0). The band of a straight outline is thus `band_px` pixels thick, inside the
//! thing; the image border is not an outline.
//!
//! The *silhouette-first share* after a fraction f of the strokes (default 25 %) is
//!
//! ```text
//!   (band pixels covered / band pixels) ÷ (canvas pixels covered / canvas pixels)
//! ```
//!
//! with "covered" as in [`super::replay`]. 1 means the band fills no faster than the canvas;
//! above 1, outlines come first. Its maximum, `canvas pixels / band pixels`, is reached when
//! everything drawn so far lies inside the band.

use serde::Serialize;

use crate::scene::Scene;

/// The things' boundary band (see the module doc), one flag a pixel, row-major.
pub fn boundary_band(scene: &Scene, band_px: f32) -> Vec<bool> {
    let (w, h) = (scene.width_px, scene.height_px);
    let ids = &scene.panoptic;
    let things = scene.thing_ids();
    let r = band_px.max(0.0);
    let reach = r.ceil() as i64;
    let offsets: Vec<(i64, i64)> = (-reach..=reach)
        .flat_map(|dy| (-reach..=reach).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f32).sqrt() < r)
        .collect();
    let mut band = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let id = ids[y * w + x];
            if !things.contains(&id) {
                continue;
            }
            let outline = (x > 0 && ids[y * w + x - 1] != id)
                || (x + 1 < w && ids[y * w + x + 1] != id)
                || (y > 0 && ids[(y - 1) * w + x] != id)
                || (y + 1 < h && ids[(y + 1) * w + x] != id);
            if !outline {
                continue;
            }
            for &(dx, dy) in &offsets {
                let (px, py) = (x as i64 + dx, y as i64 + dy);
                if px < 0 || py < 0 || px >= w as i64 || py >= h as i64 {
                    continue;
                }
                let i = py as usize * w + px as usize;
                if ids[i] == id {
                    band[i] = true;
                }
            }
        }
    }
    band
}

/// The silhouette-first figures at one point of the drawing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SilhouetteFirst {
    /// Width of the boundary band (px).
    pub band_px: f32,
    /// Fraction of the strokes drawn.
    pub fraction: f64,
    /// Strokes drawn.
    pub strokes: usize,
    /// Pixels in the band.
    pub band_pixels: usize,
    /// Share of the band covered.
    pub band_covered: f64,
    /// Share of the canvas covered.
    pub canvas_covered: f64,
    /// `band_covered / canvas_covered`; `null` without things or before anything is covered.
    pub share: Option<f64>,
    /// The share an order drawing only inside the band would reach (canvas ÷ band pixels).
    pub share_max: Option<f64>,
}

/// The silhouette-first share from the coverage after `strokes` (of `fraction`).
pub fn silhouette_first(
    band: &[bool],
    coverage: &[u32],
    band_px: f32,
    fraction: f64,
    strokes: usize,
) -> SilhouetteFirst {
    let band_pixels = band.iter().filter(|&&b| b).count();
    let covered = coverage.iter().filter(|&&c| c > 0).count();
    let band_hit = band
        .iter()
        .zip(coverage)
        .filter(|&(&b, &c)| b && c > 0)
        .count();
    let total = coverage.len().max(1) as f64;
    let band_covered = if band_pixels > 0 {
        band_hit as f64 / band_pixels as f64
    } else {
        f64::NAN
    };
    let canvas_covered = covered as f64 / total;
    let defined = band_pixels > 0 && covered > 0;
    SilhouetteFirst {
        band_px,
        fraction,
        strokes,
        band_pixels,
        band_covered,
        canvas_covered,
        share: defined.then(|| band_covered / canvas_covered),
        share_max: (band_pixels > 0).then(|| total / band_pixels as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::replay::add_coverage;
    use crate::evaluation::test_support::{line, square_scene};

    #[test]
    fn the_band_is_the_inner_ring_of_each_thing() {
        // Thing: the square [20, 60)². A 4 px band: columns/rows 20..24 and 56..60 of it.
        let scene = square_scene(80, 80, 20, 20, 60, 60);
        let band = boundary_band(&scene, 4.0);
        let at = |x: usize, y: usize| band[y * 80 + x];
        assert!(at(20, 40) && at(23, 40) && !at(24, 40) && !at(19, 40));
        assert!(at(59, 40) && at(56, 40) && !at(55, 40));
        assert!(at(40, 20) && !at(40, 24) && !at(40, 40));
        let ring = 40 * 40 - 32 * 32;
        assert_eq!(band.iter().filter(|&&b| b).count(), ring);
    }

    #[test]
    fn drawing_every_outer_ring_first_scores_the_maximum() {
        let (w, h) = (80usize, 80usize);
        let scene = square_scene(w, h, 20, 20, 60, 60);
        let band = boundary_band(&scene, 4.0);
        // Four straight strokes, 4 px wide, along the inside of the outline: all in the band.
        let ring = [
            line(vec![[22.0, 22.0], [58.0, 22.0]], 4.0),
            line(vec![[58.0, 22.0], [58.0, 58.0]], 4.0),
            line(vec![[58.0, 58.0], [22.0, 58.0]], 4.0),
            line(vec![[22.0, 58.0], [22.0, 22.0]], 4.0),
        ];
        let inside: Vec<_> = (0..12)
            .map(|k| {
                let y = 28.0 + 2.0 * k as f32;
                line(vec![[28.0, y], [52.0, y]], 4.0)
            })
            .collect();
        let score = |first: &[crate::plan::Stroke]| {
            let mut cov = vec![0u32; w * h];
            for s in first {
                add_coverage(s, w, h, &mut cov);
            }
            silhouette_first(&band, &cov, 4.0, 0.25, first.len())
        };
        let best = score(&ring);
        let max = (w * h) as f64 / (40 * 40 - 32 * 32) as f64;
        assert_eq!(best.share_max, Some(max));
        assert!(
            (best.share.unwrap() - max).abs() < 1e-12,
            "ring first: {best:?}"
        );
        // The insides first: no band pixel covered.
        let worst = score(&inside[..4]);
        assert_eq!(worst.share, Some(0.0));
        // Nothing drawn: undefined.
        assert_eq!(score(&[]).share, None);
    }
}
