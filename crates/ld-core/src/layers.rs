//! The final painting as stacks of strokes per pixel, for refinement: each pixel keeps the
//! strokes covering it in drawing order, so that a trial (a stroke taken away, redrawn
//! elsewhere or in another colour) recomposites only the pixels of the stroke's old and new
//! footprints, from the strokes covering each. Trials are judged by the weighted error
//! ([`ErrorWeights`]); the plain error is kept alongside for the summary.
//!
//! The stacks live in one arena of packed entries (a stroke's position in the drawing order
//! and its coverage in one `u32`) with a small head per pixel, not a vector per pixel: a
//! 2048 × 2048 painting of 20,000 strokes keeps them in under 100 MB.

use crate::footprint::{Footprint, blend, weighted_mean};
use crate::painting_error::{ErrorWeights, pixel_error};
use crate::palette::Visibility;
use crate::params::MAX_PLAN_STROKES;
use crate::render::RgbImage;

/// One stroke over one pixel: its position in the drawing order (high 24 bits) and its
/// coverage there (low 8 bits). Entries sort by position.
type Entry = u32;

#[inline]
fn entry(pos: u32, a: u8) -> Entry {
    (pos << 8) | u32::from(a)
}

#[inline]
fn pos_of(e: Entry) -> u32 {
    e >> 8
}

#[inline]
fn cov_of(e: Entry) -> u8 {
    (e & 0xff) as u8
}

/// Where one pixel's stack sits in the arena.
#[derive(Debug, Clone, Copy, Default)]
struct Head {
    start: u32,
    len: u32,
    cap: u32,
}

/// Every pixel's stack in one arena.
#[derive(Debug)]
struct Stacks {
    heads: Vec<Head>,
    arena: Vec<Entry>,
    /// Entries of the arena no stack owns any more (left behind by stacks that moved).
    abandoned: usize,
}

/// Room left for more strokes in each painted pixel's stack, so that refinement rarely moves
/// a stack (a full one moves to the end of the arena with twice its room).
const SLACK: u32 = 2;

impl Stacks {
    /// The stacks of `strokes` drawn in order on `pixels` pixels; `None` when the arena would
    /// pass 2^32 entries.
    fn new(pixels: usize, strokes: &[&Footprint]) -> Option<Self> {
        if strokes.len() > MAX_PLAN_STROKES + 1 {
            return None;
        }
        let mut heads = vec![Head::default(); pixels];
        for fp in strokes {
            for &i in &fp.pixels {
                heads[i as usize].cap += 1;
            }
        }
        let mut next = 0u64;
        for h in &mut heads {
            if h.cap > 0 {
                h.cap += SLACK;
            }
            h.start = u32::try_from(next).ok()?;
            next += u64::from(h.cap);
        }
        let mut arena = vec![0; usize::try_from(next).ok()?];
        u32::try_from(next).ok()?;
        for (pos, fp) in strokes.iter().enumerate() {
            let pos = u32::try_from(pos)
                .ok()
                .filter(|&p| p as usize <= MAX_PLAN_STROKES)?;
            for (i, a) in fp.iter() {
                let h = &mut heads[i];
                arena[(h.start + h.len) as usize] = entry(pos, a);
                h.len += 1;
            }
        }
        Some(Self {
            heads,
            arena,
            abandoned: 0,
        })
    }

    #[inline]
    fn get(&self, i: usize) -> &[Entry] {
        let h = self.heads[i];
        &self.arena[h.start as usize..(h.start + h.len) as usize]
    }

    /// Takes stroke `pos` out of pixel `i`'s stack.
    fn remove(&mut self, i: usize, pos: u32) {
        let h = &mut self.heads[i];
        let s = &mut self.arena[h.start as usize..(h.start + h.len) as usize];
        if let Some(k) = s.iter().position(|&e| pos_of(e) == pos) {
            s[k..].rotate_left(1);
            h.len -= 1;
        }
    }

    /// Puts stroke `pos` at coverage `a` into pixel `i`'s stack, in drawing order; `false`
    /// when the arena is full (2^32 entries).
    fn insert(&mut self, i: usize, pos: u32, a: u8) -> bool {
        if self.heads[i].len == self.heads[i].cap && self.abandoned > self.arena.len() / 4 {
            self.compact();
        }
        let h = self.heads[i];
        if h.len == h.cap {
            let cap = (2 * h.cap).max(SLACK);
            self.abandoned += h.cap as usize;
            let Ok(start) = u32::try_from(self.arena.len()) else {
                return false;
            };
            if u32::try_from(self.arena.len() + cap as usize).is_err() {
                return false;
            }
            // The arena grows by an eighth at a time, not by doubling (it is the largest
            // thing refinement holds).
            let room = self.arena.capacity() - self.arena.len();
            if room < cap as usize {
                self.arena
                    .reserve_exact((cap as usize).max(self.arena.len() / 8));
            }
            let old = h.start as usize..(h.start + h.len) as usize;
            self.arena.extend_from_within(old);
            self.arena.resize(start as usize + cap as usize, 0);
            self.heads[i] = Head {
                start,
                len: h.len,
                cap,
            };
        }
        let h = &mut self.heads[i];
        let s = &mut self.arena[h.start as usize..(h.start + h.len + 1) as usize];
        let at = s[..h.len as usize].partition_point(|&e| pos_of(e) < pos);
        s[at..].rotate_right(1);
        s[at] = entry(pos, a);
        h.len += 1;
        true
    }

    /// Moves every stack down over the entries no stack owns, in place, each keeping at most
    /// [`SLACK`] free entries (never more than it had), and gives the freed end back.
    fn compact(&mut self) {
        let mut order: Vec<u32> = (0..self.heads.len() as u32)
            .filter(|&i| self.heads[i as usize].cap > 0)
            .collect();
        order.sort_unstable_by_key(|&i| self.heads[i as usize].start);
        let mut write = 0u32;
        for i in order {
            let h = &mut self.heads[i as usize];
            // Stacks are visited by where they start, so `write` never passes this one's start
            // and the room it keeps ends where its old room ended, at the latest.
            let cap = h.cap.min(h.len + SLACK);
            self.arena
                .copy_within(h.start as usize..(h.start + h.len) as usize, write as usize);
            *h = Head {
                start: write,
                len: h.len,
                cap,
            };
            write += cap;
        }
        self.arena.truncate(write as usize);
        self.arena.shrink_to(write as usize + write as usize / 8);
        self.abandoned = 0;
    }
}

/// The final painting as stacks of strokes per pixel, on a paper of one colour.
#[derive(Debug)]
pub(crate) struct Layers<'a> {
    photo: &'a [u8],
    weights: ErrorWeights<'a>,
    paper: [u8; 3],
    pub(crate) image: RgbImage,
    stacks: Stacks,
    pub(crate) rgb: Vec<[u8; 3]>,
    /// The painting's error, every pixel counted once.
    pub(crate) total: u64,
    /// The painting's weighted error (what trials lower; `total` without weights).
    pub(crate) score: u64,
}

impl<'a> Layers<'a> {
    /// The painting of strokes (footprint and colour each, in drawing order) over `photo` on
    /// `paper`, each pixel's error weighted by `weights`; `None` when the strokes are too many
    /// to stack (more than [`MAX_PLAN_STROKES`], or 2^32 stroke pixels).
    pub(crate) fn new(
        (photo, weights): (&'a [u8], ErrorWeights<'a>),
        (width_px, height_px): (usize, usize),
        paper: [u8; 3],
        strokes: &[(&Footprint, [u8; 3])],
    ) -> Option<Self> {
        let footprints: Vec<&Footprint> = strokes.iter().map(|s| s.0).collect();
        let stacks = Stacks::new(width_px * height_px, &footprints)?;
        let rgb: Vec<[u8; 3]> = strokes.iter().map(|s| s.1).collect();
        let image = RgbImage::white(width_px, height_px);
        let mut layers = Self {
            photo,
            weights,
            paper,
            image,
            stacks,
            rgb,
            total: 0,
            score: 0,
        };
        let rgb = std::mem::take(&mut layers.rgb);
        layers.recolor_all(rgb);
        Some(layers)
    }

    /// The (weighted) error change if stroke `pos` (covering `old`) were taken away.
    pub(crate) fn removal(&self, old: &Footprint, pos: u32) -> i64 {
        let mut delta = 0i64;
        for (i, _) in old.iter() {
            let (below, above) = split(self.paper, self.stacks.get(i), &self.rgb, pos);
            if above.iter().any(|&e| cov_of(e) == 255) {
                continue;
            }
            let c = lay_all(below, above, &self.rgb);
            let ph = &self.photo[i * 3..i * 3 + 3];
            delta += self.weights.of(i, pixel_error(&c, ph))
                - self
                    .weights
                    .of(i, pixel_error(&self.image.data[i * 3..i * 3 + 3], ph));
        }
        delta
    }

    /// For each colour, the (weighted) error change of drawing stroke `pos` as `fp` in that colour once
    /// the stroke is taken away: with [`Layers::removal`], the change of the whole trial.
    pub(crate) fn additions(
        &self,
        pos: u32,
        fp: &Footprint,
        colors: &[[u8; 3]],
        out: &mut Vec<i64>,
    ) {
        out.clear();
        out.resize(colors.len(), 0);
        for (i, a) in fp.iter() {
            let (below, above) = split(self.paper, self.stacks.get(i), &self.rgb, pos);
            if above.iter().any(|&e| cov_of(e) == 255) {
                continue;
            }
            let ph = &self.photo[i * 3..i * 3 + 3];
            let without = self
                .weights
                .of(i, pixel_error(&lay_all(below, above, &self.rgb), ph));
            for (d, &c) in out.iter_mut().zip(colors) {
                let with = lay_all(lay(below, a, c), above, &self.rgb);
                *d += self.weights.of(i, pixel_error(&with, ph)) - without;
            }
        }
    }

    /// Makes stroke `pos` (covering `old`) cover `fp` in colour `rgb`; returns the (weighted)
    /// error change, or `None` (and changes nothing) when the stacks have no room left for it.
    pub(crate) fn apply(
        &mut self,
        old: &Footprint,
        pos: u32,
        fp: &Footprint,
        rgb: [u8; 3],
    ) -> Option<i64> {
        for (i, _) in old.iter() {
            self.stacks.remove(i, pos);
        }
        for (k, (i, a)) in fp.iter().enumerate() {
            if !self.stacks.insert(i, pos, a) {
                // Undo: the stroke goes back where it was.
                for (j, _) in fp.iter().take(k) {
                    self.stacks.remove(j, pos);
                }
                for (j, b) in old.iter() {
                    self.stacks.insert(j, pos, b);
                }
                return None;
            }
        }
        self.rgb[pos as usize] = rgb;
        let (mut delta, mut weighted) = (0i64, 0i64);
        let (stacks, rgbs, photo, image) = (&self.stacks, &self.rgb, self.photo, &mut self.image);
        let (paper, weights) = (self.paper, self.weights);
        merge(old, fp, |i| {
            let c = lay_all(paper, stacks.get(i), rgbs);
            let ph = &photo[i * 3..i * 3 + 3];
            let px = &mut image.data[i * 3..i * 3 + 3];
            let (after, before) = (pixel_error(&c, ph), pixel_error(px, ph));
            delta += i64::from(after) - i64::from(before);
            weighted += weights.of(i, after) - weights.of(i, before);
            px.copy_from_slice(&c);
        });
        self.total = self.total.wrapping_add_signed(delta);
        self.score = self.score.wrapping_add_signed(weighted);
        Some(weighted)
    }

    /// Pixel `i`'s weighted error.
    pub(crate) fn error_at(&self, i: usize) -> u32 {
        pixel_error(
            &self.image.data[i * 3..i * 3 + 3],
            &self.photo[i * 3..i * 3 + 3],
        )
        .saturating_mul(self.weights.at(i))
    }

    /// Where each palette colour shows: every stroke's visible share of each pixel (its
    /// coverage times what the strokes above leave of it). `palette_index[pos]` is stroke
    /// `pos`'s palette colour (`None` for a free colour).
    pub(crate) fn visibility(
        &self,
        palette_index: &[Option<usize>],
        k: usize,
        weights: Option<&[f32]>,
    ) -> Visibility {
        let mut v = Visibility::new(k);
        for i in 0..self.stacks.heads.len() {
            let weight = weights.map_or(1, |w| Visibility::weight_units(w.get(i).copied()));
            let ph = [
                self.photo[i * 3],
                self.photo[i * 3 + 1],
                self.photo[i * 3 + 2],
            ];
            let mut left = 255u32;
            for &e in self.stacks.get(i).iter().rev() {
                let share = u32::from(cov_of(e)) * left / 255;
                if let Some(c) = palette_index[pos_of(e) as usize] {
                    v.add(c, ph, u64::from(share) * weight);
                }
                left -= share;
                if left == 0 {
                    break;
                }
            }
        }
        v
    }

    /// Total weighted error if every stroke took the colour `rgb` gives it.
    pub(crate) fn score_with(&self, rgb: &[[u8; 3]]) -> u64 {
        (0..self.stacks.heads.len())
            .map(|i| {
                let c = lay_all(self.paper, self.stacks.get(i), rgb);
                self.weights
                    .of(i, pixel_error(&c, &self.photo[i * 3..i * 3 + 3])) as u64
            })
            .sum()
    }

    /// Gives the strokes new colours, recompositing every pixel.
    pub(crate) fn recolor_all(&mut self, rgb: Vec<[u8; 3]>) {
        self.rgb = rgb;
        let (mut total, mut score) = (0u64, 0u64);
        for i in 0..self.stacks.heads.len() {
            let c = lay_all(self.paper, self.stacks.get(i), &self.rgb);
            self.image.data[i * 3..i * 3 + 3].copy_from_slice(&c);
            let e = pixel_error(&c, &self.photo[i * 3..i * 3 + 3]);
            total += u64::from(e);
            score += self.weights.of(i, e) as u64;
        }
        self.total = total;
        self.score = score;
    }

    /// Coverage-weighted mean of the photo over the pixels where stroke `pos` is on top.
    pub(crate) fn visible_mean(&self, fp: &Footprint, pos: u32) -> Option<[f32; 3]> {
        weighted_mean(
            fp.iter()
                .filter(|&(i, _)| self.stacks.get(i).last().map(|&e| pos_of(e)) == Some(pos))
                .map(|(i, a)| {
                    let ph = &self.photo[i * 3..i * 3 + 3];
                    (f32::from(a), [ph[0], ph[1], ph[2]].map(f32::from))
                }),
        )
    }
}

/// One opaque colour laid at coverage `a` over `c`.
#[inline]
fn lay(c: [u8; 3], a: u8, s: [u8; 3]) -> [u8; 3] {
    if a == 255 {
        s
    } else {
        [
            blend(c[0], s[0], a),
            blend(c[1], s[1], a),
            blend(c[2], s[2], a),
        ]
    }
}

/// The strokes of `above` laid in order over `c`.
#[inline]
fn lay_all(c: [u8; 3], above: &[Entry], rgb: &[[u8; 3]]) -> [u8; 3] {
    above
        .iter()
        .fold(c, |c, &e| lay(c, cov_of(e), rgb[pos_of(e) as usize]))
}

/// A pixel's colour from the strokes before `pos` (on `paper`), and the strokes after it.
#[inline]
fn split<'s>(
    paper: [u8; 3],
    stack: &'s [Entry],
    rgb: &[[u8; 3]],
    pos: u32,
) -> ([u8; 3], &'s [Entry]) {
    let mut c = paper;
    let mut k = 0;
    while k < stack.len() && pos_of(stack[k]) < pos {
        c = lay(c, cov_of(stack[k]), rgb[pos_of(stack[k]) as usize]);
        k += 1;
    }
    if k < stack.len() && pos_of(stack[k]) == pos {
        k += 1;
    }
    (c, &stack[k..])
}

/// Calls `f(pixel)` for every pixel of `old` ∪ `new`, once each, in ascending order.
fn merge(old: &Footprint, new: &Footprint, mut f: impl FnMut(usize)) {
    let (a, b) = (&old.pixels, &new.pixels);
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let next = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => break,
        };
        i += usize::from(a.get(i) == Some(&next));
        j += usize::from(b.get(j) == Some(&next));
        f(next as usize);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stacks_keep_drawing_order_through_moves_and_growth() {
        let fp = |pixels: Vec<u32>| Footprint {
            coverage: vec![255; pixels.len()],
            pixels,
        };
        let (a, b) = (fp(vec![0, 1]), fp(vec![1, 2]));
        let mut s = Stacks::new(4, &[&a, &b]).unwrap();
        assert_eq!(
            s.get(1).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(),
            [0, 1]
        );
        assert!(s.get(3).is_empty());
        // Pixel 3 had no room: it moves to the end of the arena and grows.
        for pos in [5, 2, 9, 7] {
            assert!(s.insert(3, pos, 100));
        }
        assert_eq!(
            s.get(3).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(),
            [2, 5, 7, 9]
        );
        assert!(s.get(3).iter().all(|&e| cov_of(e) == 100));
        s.remove(3, 5);
        s.remove(1, 0);
        assert_eq!(
            s.get(3).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(),
            [2, 7, 9]
        );
        assert_eq!(s.get(1).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(), [1]);
        assert_eq!(s.get(0).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(), [0]);
        // Compacting keeps every stack as it was and drops what moved stacks left behind.
        let before: Vec<Vec<Entry>> = (0..4).map(|i| s.get(i).to_vec()).collect();
        let len = s.arena.len();
        s.compact();
        assert!(s.arena.len() < len, "{} of {len}", s.arena.len());
        let after: Vec<Vec<Entry>> = (0..4).map(|i| s.get(i).to_vec()).collect();
        assert_eq!(after, before);
        assert!(s.insert(0, 3, 7) && s.insert(0, 1, 7));
        assert_eq!(
            s.get(0).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(),
            [0, 1, 3]
        );
        assert_eq!(
            s.get(3).iter().map(|&e| pos_of(e)).collect::<Vec<_>>(),
            [2, 7, 9]
        );
    }
}
