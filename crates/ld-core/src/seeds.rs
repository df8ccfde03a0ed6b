//! Step 3 of the method: stroke seeds (paper §III-B).
//!
//! Prediction p_i gets |S_i| = size(p_i)/size(I) · N seeds, rounded by largest remainder so
//! that the total is exactly N. The seeds are the centroids of |S_i| SLIC-like superpixels
//! (CIELAB colour + position) computed inside p_i's mask; a centroid that falls outside a
//! non-convex mask snaps to the nearest pixel of its own superpixel.

use crate::color::{Lab, dist2};

/// A stroke seed: a pixel of its prediction's mask.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seed {
    pub x: u32,
    pub y: u32,
    /// Pixels in the seed's superpixel.
    pub superpixel_px: u32,
}

/// Superpixel parameters.
#[derive(Debug, Clone, Copy)]
pub struct SlicParams {
    /// Weight of space against colour (SLIC's m; 10 is SLIC's usual choice for CIELAB).
    pub compactness: f32,
    /// k-means iterations (SLIC converges in about 10).
    pub iterations: usize,
}

impl Default for SlicParams {
    fn default() -> Self {
        Self {
            compactness: 10.0,
            iterations: 10,
        }
    }
}

/// Seed counts per prediction: proportional to area, largest-remainder rounding, summing to
/// exactly `n`. Ties in the remainder go to the earlier prediction.
pub fn seed_counts(areas: &[usize], n: usize) -> Vec<usize> {
    let total: usize = areas.iter().sum();
    if total == 0 {
        return vec![0; areas.len()];
    }
    let mut counts = Vec::with_capacity(areas.len());
    let mut remainders = Vec::with_capacity(areas.len());
    for (i, &a) in areas.iter().enumerate() {
        let exact = a as u128 * n as u128;
        counts.push((exact / total as u128) as usize);
        remainders.push((exact % total as u128, i));
    }
    let missing = n - counts.iter().sum::<usize>();
    remainders.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for &(_, i) in remainders.iter().take(missing) {
        counts[i] += 1;
    }
    counts
}

/// Reusable buffers for superpixel computation over one image.
#[derive(Debug)]
pub struct SlicWorkspace {
    width: usize,
    best_dist: Vec<f32>,
    label: Vec<u32>,
    /// Which prediction each pixel belongs to (index into the prediction list).
    owner: Vec<u32>,
}

const UNASSIGNED: u32 = u32::MAX;

impl SlicWorkspace {
    /// `owner[i]` is the prediction of pixel i.
    pub fn new(width: usize, owner: Vec<u32>) -> Self {
        let n = owner.len();
        Self {
            width,
            best_dist: vec![f32::INFINITY; n],
            label: vec![UNASSIGNED; n],
            owner,
        }
    }

    /// The superpixel of pixel `i` as (prediction, index of its seed), once that prediction's
    /// seeds are computed; `None` for a pixel no superpixel took.
    pub fn superpixel(&self, i: usize) -> Option<(u32, u32)> {
        let (owner, label) = (*self.owner.get(i)?, *self.label.get(i)?);
        (owner != UNASSIGNED && label != UNASSIGNED).then_some((owner, label))
    }

    /// Computes `k` seeds inside prediction `pred` whose pixels (row-major, ascending) are given.
    pub fn seeds(
        &mut self,
        lab: &[Lab],
        pred: u32,
        pixels: &[u32],
        k: usize,
        params: SlicParams,
    ) -> Vec<Seed> {
        if k == 0 || pixels.is_empty() {
            return Vec::new();
        }
        let w = self.width;
        let xy = |i: u32| ((i as usize % w) as f32, (i as usize / w) as f32);
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        for &i in pixels {
            let (x, y) = (i as usize % w, i as usize / w);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let step = (pixels.len() as f32 / k as f32).sqrt().max(1.0);
        let init = initial_centers(self, pred, pixels, k, step, (x0, y0, x1, y1));
        let mut centers: Vec<Center> = init
            .iter()
            .map(|&i| {
                let (x, y) = xy(i);
                Center {
                    lab: lab[i as usize],
                    x,
                    y,
                }
            })
            .collect();

        let m2_over_s2 = (params.compactness / step).powi(2);
        let radius = step.ceil() as isize;
        let (wi, hx0, hy0, hx1, hy1) = (
            w as isize,
            x0 as isize,
            y0 as isize,
            x1 as isize,
            y1 as isize,
        );
        for _ in 0..params.iterations.max(1) {
            for &i in pixels {
                self.best_dist[i as usize] = f32::INFINITY;
                self.label[i as usize] = UNASSIGNED;
            }
            for (c_idx, c) in centers.iter().enumerate() {
                let (cx, cy) = (c.x.round() as isize, c.y.round() as isize);
                for y in (cy - radius).max(hy0)..=(cy + radius).min(hy1) {
                    let row = y * wi;
                    let dy = y as f32 - c.y;
                    for x in (cx - radius).max(hx0)..=(cx + radius).min(hx1) {
                        let i = (row + x) as usize;
                        if self.owner[i] != pred {
                            continue;
                        }
                        let dx = x as f32 - c.x;
                        let d = dist2(lab[i], c.lab) + (dx * dx + dy * dy) * m2_over_s2;
                        if d < self.best_dist[i] {
                            self.best_dist[i] = d;
                            self.label[i] = c_idx as u32;
                        }
                    }
                }
            }
            let mut sums = vec![[0f64; 6]; centers.len()];
            for &i in pixels {
                let l = self.label[i as usize];
                if l == UNASSIGNED {
                    continue;
                }
                let (x, y) = xy(i);
                let p = lab[i as usize];
                let s = &mut sums[l as usize];
                s[0] += f64::from(p[0]);
                s[1] += f64::from(p[1]);
                s[2] += f64::from(p[2]);
                s[3] += f64::from(x);
                s[4] += f64::from(y);
                s[5] += 1.0;
            }
            for (c, s) in centers.iter_mut().zip(&sums) {
                if s[5] > 0.0 {
                    let n = s[5];
                    c.lab = [(s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32];
                    c.x = (s[3] / n) as f32;
                    c.y = (s[4] / n) as f32;
                }
            }
        }

        // Seed = centroid of each superpixel's pixels, snapped into the superpixel if outside.
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); centers.len()];
        for &i in pixels {
            let l = self.label[i as usize];
            if l != UNASSIGNED {
                members[l as usize].push(i);
            }
        }
        centers
            .iter()
            .zip(&members)
            .zip(&init)
            .enumerate()
            .map(|(c_idx, ((c, mem), &fallback))| {
                if mem.is_empty() {
                    let (x, y) = xy(fallback);
                    return Seed {
                        x: x as u32,
                        y: y as u32,
                        superpixel_px: 0,
                    };
                }
                let (cx, cy) = (c.x.round() as usize, c.y.round() as usize);
                let ci = cy * w + cx;
                let inside = self.owner.get(ci) == Some(&pred) && self.label[ci] as usize == c_idx;
                let (x, y) = if inside {
                    (cx, cy)
                } else {
                    let best = mem
                        .iter()
                        .min_by(|&&a, &&b| {
                            let (ax, ay) = xy(a);
                            let (bx, by) = xy(b);
                            let da = (ax - c.x).powi(2) + (ay - c.y).powi(2);
                            let db = (bx - c.x).powi(2) + (by - c.y).powi(2);
                            da.total_cmp(&db).then(a.cmp(&b))
                        })
                        .copied()
                        .unwrap_or(fallback);
                    (best as usize % w, best as usize / w)
                };
                Seed {
                    x: x as u32,
                    y: y as u32,
                    superpixel_px: mem.len() as u32,
                }
            })
            .collect()
    }
}

#[derive(Debug, Clone, Copy)]
struct Center {
    lab: Lab,
    x: f32,
    y: f32,
}

/// Initial centres: a regular grid at the superpixel step over the mask's bounding box, kept
/// where it lands inside the mask; refined until there are at least k, then thinned evenly to
/// exactly k.
fn initial_centers(
    ws: &SlicWorkspace,
    pred: u32,
    pixels: &[u32],
    k: usize,
    mut step: f32,
    bbox: (usize, usize, usize, usize),
) -> Vec<u32> {
    let (x0, y0, x1, y1) = bbox;
    let w = ws.width;
    let candidates = loop {
        let mut c = Vec::new();
        let mut y = y0 as f32 + step / 2.0;
        while y <= y1 as f32 + 0.5 {
            let mut x = x0 as f32 + step / 2.0;
            while x <= x1 as f32 + 0.5 {
                let (xi, yi) = ((x as usize).min(x1), (y as usize).min(y1));
                let i = yi * w + xi;
                if ws.owner[i] == pred {
                    c.push(i as u32);
                }
                x += step;
            }
            y += step;
        }
        c.dedup();
        if c.len() >= k {
            break c;
        }
        if step <= 1.0 {
            break pixels.to_vec();
        }
        step = (step / 1.5).max(1.0);
    };
    let n = candidates.len();
    (0..k.min(n))
        .map(|j| candidates[j * n / k.min(n)])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_sum_to_n_and_follow_area() {
        let c = seed_counts(&[500, 300, 200], 10);
        assert_eq!(c, vec![5, 3, 2]);
        let c = seed_counts(&[1, 1, 1], 2);
        assert_eq!(c.iter().sum::<usize>(), 2);
        assert_eq!(c, vec![1, 1, 0]);
        let c = seed_counts(&[333, 333, 334], 1000);
        assert_eq!(c.iter().sum::<usize>(), 1000);
    }

    fn workspace_two_regions(w: usize, h: usize) -> (SlicWorkspace, Vec<Lab>, Vec<u32>) {
        // Left region 0 (dark), right region 1 (bright), a C-shaped hole of region 1 in region 0.
        let owner: Vec<u32> = (0..w * h).map(|i| u32::from(i % w >= w / 2)).collect();
        let lab: Vec<Lab> = (0..w * h)
            .map(|i| {
                if i % w >= w / 2 {
                    [80.0, 0.0, 0.0]
                } else {
                    [20.0, (i % 7) as f32, 0.0]
                }
            })
            .collect();
        let pixels0: Vec<u32> = (0..(w * h) as u32)
            .filter(|&i| owner[i as usize] == 0)
            .collect();
        (SlicWorkspace::new(w, owner), lab, pixels0)
    }

    #[test]
    fn seeds_are_exactly_k_and_inside_the_mask() {
        let (mut ws, lab, px) = workspace_two_regions(64, 48);
        for k in [1, 3, 17, 40, 200] {
            let seeds = ws.seeds(&lab, 0, &px, k, SlicParams::default());
            assert_eq!(seeds.len(), k);
            for s in &seeds {
                assert!(
                    (s.x as usize) < 32 && (s.y as usize) < 48,
                    "{s:?} outside the left half"
                );
            }
        }
    }

    #[test]
    fn centroid_outside_a_ring_snaps_into_it() {
        // A ring: the centroid of one superpixel covering it lies in the hole.
        let (w, h) = (41usize, 41usize);
        let owner: Vec<u32> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32 - 20.0, (i / w) as f32 - 20.0);
                let r = (x * x + y * y).sqrt();
                if (15.0..=20.0).contains(&r) { 0 } else { 1 }
            })
            .collect();
        let px: Vec<u32> = (0..(w * h) as u32)
            .filter(|&i| owner[i as usize] == 0)
            .collect();
        let lab = vec![[50.0, 0.0, 0.0]; w * h];
        let mut ws = SlicWorkspace::new(w, owner.clone());
        let seeds = ws.seeds(
            &lab,
            0,
            &px,
            1,
            SlicParams {
                compactness: 10.0,
                iterations: 5,
            },
        );
        let s = seeds[0];
        assert_eq!(
            owner[s.y as usize * w + s.x as usize],
            0,
            "seed {s:?} is not on the ring"
        );
    }
}
