//! Which of the user's pens paint this photo: at most k of the pens of a pen file
//! ([`crate::pen_file`]), chosen to minimise the quantisation error of the photo, and the
//! pens' widths at the plan's scale.
//!
//! The choice is k-medoids over the pen colours (the medoids may only be pens): the photo's
//! colours are binned (5 bits a channel, each bin at the weighted mean of its pixels, each
//! pixel weighted — uniformly, or by a saliency mask), and the error of a set of pens is the
//! weighted distance, in the plan's colour space, from every bin to the nearest pen or to
//! the paper (where the photo is the paper's colour no pen is needed). Greedy first (the pen
//! that lowers the error most, again, until k pens or until no pen lowers it), then swaps (a
//! chosen pen for one left in the drawer, the best swap each round, while one lowers the
//! error). Pens of several widths form one group per width — the strokes of each width
//! paint the whole picture, broad first, fine last — and the error is the mean over the
//! widths that have a pen. Refinement then swaps pens for others of the drawer where the
//! painting shows they fit better ([`crate::palette::Visibility::best_pens`]).

use crate::color::{rgb_f32, rgb_to_lab};
use crate::palette::{ColorSpace, DrawerPen};
use crate::pen_file::PenFile;
use crate::plotter::PaperFit;

/// Bits a channel of the photo's colour histogram keeps.
pub const HISTOGRAM_BITS: u32 = 5;

/// Most rounds of swaps.
pub const MAX_SWAP_ROUNDS: usize = 100;

/// The pens of `file` at the scale of a `width_px × height_px` image fitted inside a paper of
/// `paper_mm` (uniform scale, centred: [`PaperFit`], the fit of `ld-cli export` and of the
/// cell's canvas): a pen's width in px is its `width_mm` over the fit's mm per px.
pub fn drawer_at_scale(
    file: &PenFile,
    (width_px, height_px): (usize, usize),
    paper_mm: [f64; 2],
) -> crate::Result<Vec<DrawerPen>> {
    let fit = PaperFit::new(width_px, height_px, Some((paper_mm[0], paper_mm[1])), 0.0)?;
    Ok(file
        .pen
        .iter()
        .map(|p| DrawerPen {
            rgb: p.color,
            width_px: (p.width_mm / fit.mm_per_px) as f32,
        })
        .collect())
}

/// The photo's colours binned, with the weights of their pixels.
struct Histogram {
    /// Per occupied bin: its colour in the plan's space and its weight.
    coords: Vec<[f32; 3]>,
    weights: Vec<f64>,
}

impl Histogram {
    fn of(photo: &[u8], weights: Option<&[f32]>, space: ColorSpace) -> Self {
        let shift = 8 - HISTOGRAM_BITS;
        let bins = 1usize << (3 * HISTOGRAM_BITS);
        let mut sums = vec![[0f64; 4]; bins];
        for (i, p) in photo.chunks_exact(3).enumerate() {
            let w = weights.map_or(1.0, |w| w.get(i).copied().unwrap_or(0.0));
            if !(w.is_finite() && w > 0.0) {
                continue;
            }
            let w = f64::from(w);
            let b = (usize::from(p[0] >> shift) << (2 * HISTOGRAM_BITS))
                | (usize::from(p[1] >> shift) << HISTOGRAM_BITS)
                | usize::from(p[2] >> shift);
            let s = &mut sums[b];
            for c in 0..3 {
                s[c] += w * f64::from(p[c]);
            }
            s[3] += w;
        }
        let mut coords = Vec::new();
        let mut ws = Vec::new();
        for s in sums.iter().filter(|s| s[3] > 0.0) {
            let mean = [s[0] / s[3], s[1] / s[3], s[2] / s[3]].map(|v| v as f32);
            coords.push(match space {
                ColorSpace::Rgb => mean,
                ColorSpace::Lab => rgb_to_lab(mean.map(|v| v.round().clamp(0.0, 255.0) as u8)),
            });
            ws.push(s[3]);
        }
        Self {
            coords,
            weights: ws,
        }
    }
}

fn to_space(c: [u8; 3], space: ColorSpace) -> [f32; 3] {
    match space {
        ColorSpace::Rgb => rgb_f32(c),
        ColorSpace::Lab => rgb_to_lab(c),
    }
}

fn distance(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d = |i: usize| f64::from(a[i] - b[i]);
    (d(0) * d(0) + d(1) * d(1) + d(2) * d(2)).sqrt()
}

/// Sentinel of "the paper is the nearest".
const PAPER: usize = usize::MAX;

/// The search state: the distances and, per width group, each bin's nearest and second
/// nearest chosen pen (or the paper).
struct Search {
    /// `dist[c][b]`: candidate c to bin b.
    dist: Vec<Vec<f64>>,
    paper: Vec<f64>,
    weights: Vec<f64>,
    group: Vec<usize>,
    groups: usize,
    chosen: Vec<bool>,
    near1: Vec<Vec<f64>>,
    arg1: Vec<Vec<usize>>,
    near2: Vec<Vec<f64>>,
}

impl Search {
    fn weighted(&self, f: impl Fn(usize) -> f64) -> f64 {
        self.weights.iter().enumerate().map(|(b, w)| w * f(b)).sum()
    }

    /// Rebuilds group g's nearest and second nearest from its chosen pens and the paper.
    fn rebuild(&mut self, g: usize) {
        let bins = self.paper.len();
        let (mut n1, mut a1, mut n2) = (
            self.paper.clone(),
            vec![PAPER; bins],
            vec![f64::INFINITY; bins],
        );
        for c in (0..self.dist.len()).filter(|&c| self.chosen[c] && self.group[c] == g) {
            for b in 0..bins {
                let d = self.dist[c][b];
                if d < n1[b] {
                    n2[b] = n1[b];
                    n1[b] = d;
                    a1[b] = c;
                } else if d < n2[b] {
                    n2[b] = d;
                }
            }
        }
        self.near1[g] = n1;
        self.arg1[g] = a1;
        self.near2[g] = n2;
    }

    fn count(&self, g: usize) -> usize {
        (0..self.dist.len())
            .filter(|&c| self.chosen[c] && self.group[c] == g)
            .count()
    }

    /// The error of the chosen pens: the mean over the groups with a pen of each group's
    /// weighted distance (`costs[g]`, `counts[g]` pens); every bin on paper when none has one.
    fn error(&self, costs: &[f64], counts: &[usize]) -> f64 {
        let used: Vec<usize> = (0..self.groups).filter(|&g| counts[g] > 0).collect();
        if used.is_empty() {
            return self.weighted(|b| self.paper[b]);
        }
        used.iter().map(|&g| costs[g]).sum::<f64>() / used.len() as f64
    }

    fn state(&self) -> (Vec<f64>, Vec<usize>) {
        let costs = (0..self.groups)
            .map(|g| self.weighted(|b| self.near1[g][b]))
            .collect();
        let counts = (0..self.groups).map(|g| self.count(g)).collect();
        (costs, counts)
    }
}

/// Improvements smaller than this share of the error count as none.
const EPSILON: f64 = 1e-9;

/// At most `k` pens of `drawer` (all of them without `k`) for `photo` (RGB bytes; `weights`
/// one per pixel, uniform when `None`), chosen as the module doc says, in the plan's colour
/// `space`, on `paper`: their indices into `drawer`, ascending. Pens with the colour and
/// width of an earlier one are never chosen.
pub fn choose_pens(
    photo: &[u8],
    weights: Option<&[f32]>,
    drawer: &[DrawerPen],
    k: Option<usize>,
    space: ColorSpace,
    paper: [u8; 3],
) -> Vec<usize> {
    let mut candidates: Vec<usize> = Vec::new();
    for (i, p) in drawer.iter().enumerate() {
        if !candidates.iter().any(|&c| drawer[c] == *p) {
            candidates.push(i);
        }
    }
    let k = k.unwrap_or(candidates.len());
    if k >= candidates.len() {
        return candidates;
    }
    let hist = Histogram::of(photo, weights, space);
    let paper_at = to_space(paper, space);
    let mut widths: Vec<u32> = Vec::new();
    let group: Vec<usize> = candidates
        .iter()
        .map(|&c| {
            let bits = drawer[c].width_px.to_bits();
            widths.iter().position(|&w| w == bits).unwrap_or_else(|| {
                widths.push(bits);
                widths.len() - 1
            })
        })
        .collect();
    let groups = widths.len();
    let paper_dist: Vec<f64> = hist.coords.iter().map(|&b| distance(b, paper_at)).collect();
    let mut s = Search {
        dist: candidates
            .iter()
            .map(|&c| {
                let at = to_space(drawer[c].rgb, space);
                hist.coords.iter().map(|&b| distance(b, at)).collect()
            })
            .collect(),
        near1: vec![paper_dist.clone(); groups],
        arg1: vec![vec![PAPER; paper_dist.len()]; groups],
        near2: vec![vec![f64::INFINITY; paper_dist.len()]; groups],
        paper: paper_dist,
        weights: hist.weights,
        group,
        groups,
        chosen: vec![false; candidates.len()],
    };
    greedy(&mut s, k);
    swaps(&mut s);
    (0..candidates.len())
        .filter(|&c| s.chosen[c])
        .map(|c| candidates[c])
        .collect()
}

/// Adds the pen that lowers the error most, until `k` pens or until none lowers it.
fn greedy(s: &mut Search, k: usize) {
    let (mut costs, mut counts) = s.state();
    let mut error = s.error(&costs, &counts);
    for _ in 0..k {
        let mut best: Option<(f64, usize, f64)> = None;
        for c in (0..s.dist.len()).filter(|&c| !s.chosen[c]) {
            let g = s.group[c];
            let cost = s.weighted(|b| s.near1[g][b].min(s.dist[c][b]));
            let (old_cost, old_count) = (costs[g], counts[g]);
            costs[g] = cost;
            counts[g] += 1;
            let e = s.error(&costs, &counts);
            costs[g] = old_cost;
            counts[g] = old_count;
            if best.is_none_or(|(b, _, _)| e < b) {
                best = Some((e, c, cost));
            }
        }
        let Some((e, c, cost)) = best.filter(|(e, _, _)| *e < error * (1.0 - EPSILON)) else {
            break;
        };
        s.chosen[c] = true;
        let g = s.group[c];
        s.rebuild(g);
        costs[g] = cost;
        counts[g] += 1;
        error = e;
    }
}

/// Swaps a chosen pen for one left in the drawer, the best swap each round, while one lowers
/// the error.
fn swaps(s: &mut Search) {
    for _ in 0..MAX_SWAP_ROUNDS {
        let (costs, counts) = s.state();
        let error = s.error(&costs, &counts);
        let chosen: Vec<usize> = (0..s.dist.len()).filter(|&c| s.chosen[c]).collect();
        let left: Vec<usize> = (0..s.dist.len()).filter(|&c| !s.chosen[c]).collect();
        // What each group costs without one of its pens, and with one more.
        let without = |i: usize, b: usize| {
            let g = s.group[i];
            if s.arg1[g][b] == i {
                s.near2[g][b]
            } else {
                s.near1[g][b]
            }
        };
        let removed: Vec<f64> = chosen
            .iter()
            .map(|&i| s.weighted(|b| without(i, b)))
            .collect();
        let added: Vec<f64> = left
            .iter()
            .map(|&j| {
                let g = s.group[j];
                s.weighted(|b| s.near1[g][b].min(s.dist[j][b]))
            })
            .collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for (a, &i) in chosen.iter().enumerate() {
            for (z, &j) in left.iter().enumerate() {
                let (gi, gj) = (s.group[i], s.group[j]);
                let mut c2 = costs.clone();
                let mut n2 = counts.clone();
                if gi == gj {
                    c2[gi] = s.weighted(|b| without(i, b).min(s.dist[j][b]));
                } else {
                    c2[gi] = removed[a];
                    n2[gi] -= 1;
                    c2[gj] = added[z];
                    n2[gj] += 1;
                }
                let e = s.error(&c2, &n2);
                if best.is_none_or(|(b, _, _)| e < b) {
                    best = Some((e, i, j));
                }
            }
        }
        let Some((_, i, j)) = best.filter(|(e, _, _)| *e < error * (1.0 - EPSILON)) else {
            break;
        };
        s.chosen[i] = false;
        s.chosen[j] = true;
        let (gi, gj) = (s.group[i], s.group[j]);
        s.rebuild(gi);
        if gj != gi {
            s.rebuild(gj);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pen(rgb: [u8; 3]) -> DrawerPen {
        DrawerPen { rgb, width_px: 3.0 }
    }

    /// A photo of equal parts of `colors`.
    fn photo(colors: &[[u8; 3]], each: usize) -> Vec<u8> {
        colors.iter().flat_map(|c| c.repeat(each)).collect()
    }

    #[test]
    fn the_pens_that_paint_the_photo_are_chosen_not_the_first_ones() {
        let drawer: Vec<DrawerPen> = [
            [250, 250, 0],
            [0, 200, 255],
            [128, 128, 128],
            [200, 30, 30],
            [30, 30, 200],
            [20, 20, 20],
        ]
        .map(pen)
        .to_vec();
        let img = photo(&[[198, 32, 31], [31, 29, 197], [22, 19, 21]], 500);
        let chosen = choose_pens(&img, None, &drawer, Some(3), ColorSpace::Rgb, [255; 3]);
        assert_eq!(chosen, vec![3, 4, 5]);
        // Lab picks the same here; all pens without k; fewer than k when no pen helps more.
        assert_eq!(
            choose_pens(&img, None, &drawer, Some(3), ColorSpace::Lab, [255; 3]),
            vec![3, 4, 5]
        );
        assert_eq!(
            choose_pens(&img, None, &drawer, None, ColorSpace::Rgb, [255; 3]).len(),
            6
        );
        let flat = photo(&[[200, 30, 30]], 100);
        assert_eq!(
            choose_pens(&flat, None, &drawer, Some(4), ColorSpace::Rgb, [255; 3]),
            vec![3]
        );
        // Where the photo is the paper's colour, no pen is needed for it.
        let on_paper = photo(&[[255, 255, 255], [20, 20, 20]], 400);
        assert_eq!(
            choose_pens(&on_paper, None, &drawer, Some(2), ColorSpace::Rgb, [255; 3]),
            vec![5]
        );
    }

    #[test]
    fn weights_decide_what_matters() {
        let drawer = [[200, 30, 30], [30, 30, 200]].map(pen).to_vec();
        let img = photo(&[[200, 30, 30], [30, 30, 200]], 10);
        let blue_matters: Vec<f32> = (0..20).map(|i| if i < 10 { 0.1 } else { 5.0 }).collect();
        let red_matters: Vec<f32> = blue_matters.iter().rev().copied().collect();
        let pick =
            |w: &[f32]| choose_pens(&img, Some(w), &drawer, Some(1), ColorSpace::Rgb, [255; 3]);
        assert_eq!(pick(&blue_matters), vec![1]);
        assert_eq!(pick(&red_matters), vec![0]);
    }

    #[test]
    fn the_subject_weights_prefer_the_subjects_pen() {
        // A small red thing on a large background of two greys: two pens of the two greys
        // and the red.
        let scene = crate::importance::tests::red_on_grey(40, 4);
        let drawer = [[110, 110, 110], [150, 150, 150], [220, 30, 30]]
            .map(pen)
            .to_vec();
        let w = crate::importance::subject_weights(&scene);
        let pick = |w: Option<&[f32]>| {
            let mut p = choose_pens(&scene.image, w, &drawer, Some(2), ColorSpace::Rgb, [255; 3]);
            p.sort_unstable();
            p
        };
        assert_eq!(pick(None), vec![0, 1], "every pixel the same: the greys");
        assert!(pick(Some(&w)).contains(&2), "the subject first: the red");
    }

    #[test]
    fn swaps_undo_a_greedy_first_choice() {
        // Greedy takes the grey between the two clusters first; with two pens the two cluster
        // colours are better, and the swap finds them.
        let drawer = [[128, 128, 128], [40, 40, 40], [215, 215, 215]]
            .map(pen)
            .to_vec();
        let img = photo(&[[40, 40, 40], [215, 215, 215]], 100);
        let chosen = choose_pens(&img, None, &drawer, Some(2), ColorSpace::Rgb, [0, 0, 255]);
        assert_eq!(chosen, vec![1, 2]);
    }

    #[test]
    fn pens_of_each_width_paint_the_whole_picture() {
        // A broad and a fine width, two colours each: a 2-pen choice takes one width's pair
        // rather than one pen of each width that leaves half the colours to the other.
        let mut drawer = [[200, 30, 30], [30, 30, 200]].map(pen).to_vec();
        drawer.extend([[200, 30, 30], [30, 30, 200]].map(|rgb| DrawerPen { rgb, width_px: 9.0 }));
        let img = photo(&[[200, 30, 30], [30, 30, 200]], 100);
        let chosen = choose_pens(&img, None, &drawer, Some(2), ColorSpace::Rgb, [255; 3]);
        let widths: Vec<f32> = chosen.iter().map(|&c| drawer[c].width_px).collect();
        assert_eq!(widths[0], widths[1], "{chosen:?}");
        // Duplicates are never chosen twice.
        let twice = [[200, 30, 30], [200, 30, 30]].map(pen).to_vec();
        assert_eq!(
            choose_pens(&img, None, &twice, None, ColorSpace::Rgb, [255; 3]),
            vec![0]
        );
    }

    #[test]
    fn widths_are_the_pens_mm_at_the_fit_of_the_image_on_the_paper() {
        let file = PenFile::parse(
            "[[pen]]\nname = \"a\"\ncolor = \"#000\"\nwidth_mm = 0.8\n",
            "x",
        )
        .unwrap();
        // 512 px wide on 160 mm: 0.3125 mm a px, so 0.8 mm is 2.56 px; a tall image fits by
        // its height.
        let d = drawer_at_scale(&file, (512, 512), [160.0, 200.0]).unwrap();
        assert!((d[0].width_px - 2.56).abs() < 1e-5, "{d:?}");
        let tall = drawer_at_scale(&file, (100, 400), [160.0, 200.0]).unwrap();
        assert!((tall[0].width_px - 1.6).abs() < 1e-5, "{tall:?}");
    }
}
