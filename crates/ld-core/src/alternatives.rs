//! Fitted strokes, step two: when no variant of a seed's stroke lowers the painting error, the
//! stroke moves to another pixel of the seed's superpixel — one in the same depth bin and the
//! same cell of the frame grid, so that the stroke keeps its prediction, its frame and its
//! place in the order (Algorithms 1–2 unchanged) and N stays exact.
//!
//! Candidates are the superpixel's pixels the canvas paints worst so far, at least a stroke
//! width apart.

use crate::render::{CanvasPixels, RgbImage};
use crate::seeds::SlicWorkspace;

/// Alternative seeds tried for a stroke that would raise the error.
pub const ALTERNATIVE_SEEDS: usize = 3;

/// The pixels of every superpixel, indexed by (prediction rank, seed index).
#[derive(Debug, Clone, Default)]
pub struct Superpixels {
    /// First global superpixel of each prediction.
    first: Vec<usize>,
    /// Start of each global superpixel's pixels in `pixels` (one extra at the end).
    offsets: Vec<usize>,
    pixels: Vec<u32>,
}

impl Superpixels {
    /// Collects the superpixels of `ws` once every prediction's seeds are computed;
    /// `seed_counts[r]` is the number of seeds of prediction r.
    pub fn collect(ws: &SlicWorkspace, pixel_count: usize, seed_counts: &[usize]) -> Self {
        let mut first = Vec::with_capacity(seed_counts.len());
        let mut total = 0;
        for &c in seed_counts {
            first.push(total);
            total += c;
        }
        let global = |i: usize| {
            ws.superpixel(i).and_then(|(r, s)| {
                let (r, s) = (r as usize, s as usize);
                (s < *seed_counts.get(r)?).then(|| first[r] + s)
            })
        };
        let mut offsets = vec![0usize; total + 1];
        for i in 0..pixel_count {
            if let Some(g) = global(i) {
                offsets[g + 1] += 1;
            }
        }
        for g in 0..total {
            offsets[g + 1] += offsets[g];
        }
        let mut fill = offsets.clone();
        let mut pixels = vec![0u32; offsets[total]];
        for i in 0..pixel_count {
            if let Some(g) = global(i) {
                pixels[fill[g]] = i as u32;
                fill[g] += 1;
            }
        }
        Self {
            first,
            offsets,
            pixels,
        }
    }

    /// Pixels (row-major, ascending) of seed `seed` of prediction `rank`.
    pub fn pixels(&self, rank: usize, seed: usize) -> &[u32] {
        let Some(g) = self.first.get(rank).map(|f| f + seed) else {
            return &[];
        };
        match (self.offsets.get(g), self.offsets.get(g + 1)) {
            (Some(&a), Some(&b)) => &self.pixels[a..b],
            _ => &[],
        }
    }
}

/// Up to `count` alternative seeds among `pixels` (of an image `width_px` wide) that
/// `keeps_place` accepts: the worst painted first (by `error_at`, ties by pixel index), each at
/// least `gap_px` from the seed and from the others.
pub fn alternative_seeds(
    pixels: &[u32],
    width_px: usize,
    error_at: impl Fn(usize) -> u32,
    seed: (u32, u32),
    keeps_place: impl Fn(usize) -> bool,
    count: usize,
    gap_px: f32,
) -> Vec<(u32, u32)> {
    let mut ranked: Vec<(u32, u32)> = pixels
        .iter()
        .map(|&i| (error_at(i as usize), i))
        .filter(|&(e, i)| e > 0 && keeps_place(i as usize))
        .collect();
    ranked.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let gap2 = gap_px * gap_px;
    let mut chosen: Vec<(u32, u32)> = Vec::with_capacity(count);
    let far = |a: (u32, u32), b: (u32, u32)| {
        let (dx, dy) = (a.0 as f32 - b.0 as f32, a.1 as f32 - b.1 as f32);
        dx * dx + dy * dy >= gap2
    };
    for (_, i) in ranked {
        if chosen.len() == count {
            break;
        }
        let p = (
            (i as usize % width_px) as u32,
            (i as usize / width_px) as u32,
        );
        if far(p, seed) && chosen.iter().all(|&q| far(p, q)) {
            chosen.push(p);
        }
    }
    chosen
}

/// A dot that changes nothing, for the rare stroke that no variant anywhere in its superpixel
/// lets lower the error: the first of `pixels` (that `keeps_place` accepts) around which the
/// canvas is one colour that `usable` accepts, over every pixel within `width_px / 2 + 1.5`
/// (beyond the dot's anti-aliased rim). A colour laid over itself stays as it is, so the dot
/// leaves the painting — and its error — unchanged.
pub fn still_dot(
    pixels: &[u32],
    image: &RgbImage,
    keeps_place: impl Fn(usize) -> bool,
    width_px: f32,
    usable: impl Fn([u8; 3]) -> bool,
) -> Option<((u32, u32), [u8; 3])> {
    let (w, h) = (image.width_px as i64, image.height_px as i64);
    let reach = width_px / 2.0 + 1.5;
    let r = reach.ceil() as i64;
    pixels.iter().find_map(|&i| {
        let i = i as usize;
        if !keeps_place(i) {
            return None;
        }
        let (x, y) = ((i as i64) % w, (i as i64) / w);
        if x < r || y < r || x + r >= w || y + r >= h {
            return None;
        }
        let c = image.rgb_at(x as usize, y as usize);
        let uniform = (-r..=r).all(|dy| {
            (-r..=r).all(|dx| {
                (dx * dx + dy * dy) as f32 > reach * reach
                    || image.rgb_at((x + dx) as usize, (y + dy) as usize) == c
            })
        });
        (uniform && usable(c)).then_some(((x as u32, y as u32), c))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::painting_error::ErrorCanvas;

    #[test]
    fn superpixels_partition_their_prediction() {
        // Two predictions side by side, 3 and 2 seeds.
        let (w, h) = (30, 20);
        let owner: Vec<u32> = (0..w * h).map(|i| u32::from(i % w >= 18)).collect();
        let lab = vec![[50.0, 0.0, 0.0]; w * h];
        let mut ws = SlicWorkspace::new(w, owner.clone());
        let px = |r: u32| -> Vec<u32> {
            (0..(w * h) as u32)
                .filter(|&i| owner[i as usize] == r)
                .collect()
        };
        let s0 = ws.seeds(&lab, 0, &px(0), 3, Default::default());
        let s1 = ws.seeds(&lab, 1, &px(1), 2, Default::default());
        let sp = Superpixels::collect(&ws, w * h, &[3, 2]);
        for (r, seeds) in [s0, s1].iter().enumerate() {
            let mut all: Vec<u32> = Vec::new();
            for (j, s) in seeds.iter().enumerate() {
                let mine = sp.pixels(r, j);
                assert_eq!(mine.len(), s.superpixel_px as usize);
                assert!(
                    mine.contains(&(s.y * w as u32 + s.x)),
                    "seed in its superpixel"
                );
                all.extend(mine);
            }
            all.sort_unstable();
            assert_eq!(all, px(r as u32));
        }
        assert!(sp.pixels(5, 0).is_empty());
    }

    #[test]
    fn alternatives_are_the_worst_painted_allowed_pixels_apart() {
        let (w, h) = (20, 10);
        let mut photo = vec![255u8; w * h * 3];
        // Pixels 3, 4 and 15 of row 2 are black: the canvas (white) is worst there.
        for x in [3usize, 4, 15] {
            photo[(2 * w + x) * 3..(2 * w + x) * 3 + 3].fill(0);
        }
        photo[(5 * w + 9) * 3] = 0; // a lesser error at (9, 5)
        let canvas = ErrorCanvas::white(&photo, w, h);
        let err = |i| canvas.error_at(i);
        let pixels: Vec<u32> = (0..(w * h) as u32).collect();
        let alt = alternative_seeds(&pixels, w, err, (0, 0), |_| true, 3, 3.0);
        assert_eq!(alt, vec![(3, 2), (15, 2), (9, 5)]);
        let alt = alternative_seeds(&pixels, w, err, (0, 0), |i| i % w != 3, 3, 3.0);
        assert_eq!(
            alt[0],
            (4, 2),
            "a pixel that would change the frame is skipped"
        );
        let alt = alternative_seeds(&pixels, w, err, (3, 2), |_| true, 3, 3.0);
        assert!(!alt.contains(&(3, 2)) && !alt.contains(&(4, 2)), "{alt:?}");
    }

    #[test]
    fn a_still_dot_sits_where_the_canvas_is_one_usable_colour() {
        let (w, h) = (30, 20);
        let mut image = RgbImage::white(w, h);
        // Grey on the left 12 columns, white elsewhere.
        for i in 0..w * h {
            if i % w < 12 {
                image.data[i * 3..i * 3 + 3].copy_from_slice(&[90, 90, 90]);
            }
        }
        let pixels: Vec<u32> = (0..(w * h) as u32).collect();
        let grey = |c: [u8; 3]| c == [90, 90, 90];
        let (at, c) = still_dot(&pixels, &image, |_| true, 6.0, grey).unwrap();
        assert_eq!(c, [90, 90, 90]);
        // Far enough from the border and from the white: 5 pixels (3 + 1.5, rounded up).
        assert!(at.0 >= 5 && at.0 + 5 < 12 && at.1 >= 5, "{at:?}");
        let fp = crate::footprint::Footprint::of(&[[at.0 as f32, at.1 as f32]], 6.0, w, h);
        let mut painted = image.clone();
        crate::footprint::paint(&mut painted, &fp, c);
        assert_eq!(painted, image, "the dot changes nothing");
        assert!(still_dot(&pixels, &image, |i| i % w > 12, 6.0, grey).is_none());
        assert!(still_dot(&pixels, &image, |_| true, 6.0, |_| false).is_none());
    }
}
