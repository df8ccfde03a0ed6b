//! Step 1 of the method: the palette. k-means (k-means++ initialisation, seeded) over the
//! image's colours in RGB (the paper's choice) or CIELAB; every stroke colour snaps to it.
//! The pixels may be weighted ([`crate::importance`]): a weighted sample counts in the
//! cluster means and in the k-means++ draws by its weight; without weights every pixel
//! counts once, the paper's plain k-means.
//!
//! A palette of the user's pens ([`Palette::of_pens`], chosen by [`crate::pen_choice`]) also
//! knows at which widths each colour is a pen: a stroke of a width takes only the colours
//! that are pens at that width, and refitting it to where its colours show swaps a pen for
//! another pen of the drawer ([`Visibility::best_pens`]), never for a colour nobody owns.

use crate::color::{Lab, dist2, image_to_lab, rgb_dist2, rgb_f32, rgb_to_lab, rgb_u8};
use crate::error::{CoreError, Result};
use crate::params::check_palette_size;
use crate::rng::Rng;

pub use crate::params::ColorSpace;

/// Most pixels k-means looks at; larger images are sampled on a regular stride.
const MAX_SAMPLES: usize = 65_536;
const MAX_ITERATIONS: usize = 30;

/// A palette of at most k colours, sorted light to dark.
#[derive(Debug, Clone, PartialEq)]
pub struct Palette {
    pub colors: Vec<[u8; 3]>,
    pub space: ColorSpace,
    coords: Vec<[f32; 3]>,
    /// For a palette of the user's pens: where its colours are pens.
    pens: Option<Box<PenWidths>>,
}

/// One pen of the user's drawer at the plan's scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawerPen {
    pub rgb: [u8; 3],
    pub width_px: f32,
}

/// Where the colours of a palette of pens are pens.
#[derive(Debug, Clone, PartialEq)]
struct PenWidths {
    /// Per palette colour, the widths (px) at which it is one of the plan's pens.
    widths: Vec<Vec<f32>>,
    /// Every pen of the drawer, which refitting may swap a colour for.
    drawer: Vec<DrawerPen>,
}

impl Palette {
    /// Builds a palette from explicit colours.
    pub fn from_colors(colors: Vec<[u8; 3]>, space: ColorSpace) -> Self {
        let coords = colors.iter().map(|&c| to_space(c, space)).collect();
        Self {
            colors,
            space,
            coords,
            pens: None,
        }
    }

    /// The palette of the pens `chosen` out of `drawer` (the user's pens at the plan's
    /// scale): one colour per pen colour, light to dark, each a pen at the widths of the
    /// chosen pens of that colour.
    pub fn of_pens(chosen: &[DrawerPen], drawer: Vec<DrawerPen>, space: ColorSpace) -> Self {
        let mut colors: Vec<[u8; 3]> = chosen.iter().map(|p| p.rgb).collect();
        light_to_dark(&mut colors);
        let widths = colors
            .iter()
            .map(|c| {
                chosen
                    .iter()
                    .filter(|p| p.rgb == *c)
                    .map(|p| p.width_px)
                    .collect()
            })
            .collect();
        Self {
            pens: Some(Box::new(PenWidths { widths, drawer })),
            ..Self::from_colors(colors, space)
        }
    }

    /// `true` for a palette of the user's pens.
    pub fn is_pens(&self) -> bool {
        self.pens.is_some()
    }

    /// `true` when colour `i` may be drawn at `width_px`: always, unless the palette is of
    /// pens and colour `i` is no pen of that width.
    pub fn allows(&self, i: usize, width_px: f32) -> bool {
        self.pens
            .as_ref()
            .is_none_or(|p| p.widths.get(i).is_some_and(|w| w.contains(&width_px)))
    }

    /// The pens (colour and width) the palette's colours are.
    pub fn pens(&self) -> Vec<DrawerPen> {
        self.pens.as_ref().map_or_else(Vec::new, |p| {
            self.colors
                .iter()
                .zip(&p.widths)
                .flat_map(|(&rgb, ws)| ws.iter().map(move |&width_px| DrawerPen { rgb, width_px }))
                .collect()
        })
    }

    /// k-means over the pixels of an RGB image (3 bytes a pixel), each pixel counted by its
    /// weight in `weights` (one a pixel; `None`: every pixel once, the paper's k-means).
    pub fn kmeans(
        rgb: &[u8],
        weights: Option<&[f32]>,
        k: usize,
        space: ColorSpace,
        seed: u64,
    ) -> Result<Self> {
        check_palette_size(k)?;
        let n = rgb.len() / 3;
        if n == 0 {
            return Err(CoreError::param("k", "the image has no pixels"));
        }
        let stride = n.div_ceil(MAX_SAMPLES);
        let sampled: Vec<u8> = rgb
            .chunks_exact(3)
            .step_by(stride)
            .flatten()
            .copied()
            .collect();
        let points: Vec<[f32; 3]> = match space {
            ColorSpace::Rgb => sampled
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]].map(f32::from))
                .collect(),
            ColorSpace::Lab => image_to_lab(&sampled),
        };
        let sample_rgb: Vec<[u8; 3]> = sampled
            .chunks_exact(3)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        let sample_weight: Vec<f64> = (0..n)
            .step_by(stride)
            .map(|i| weights.map_or(1.0, |w| pixel_weight(w, i)))
            .collect();

        let mut rng = Rng::new(seed, 0x7061_6c65);
        let mut centers = kmeans_pp(&points, &sample_weight, k, &mut rng);
        let mut assign = vec![0usize; points.len()];
        for _ in 0..MAX_ITERATIONS {
            let mut changed = false;
            for (a, p) in assign.iter_mut().zip(&points) {
                let best = nearest(&centers, *p);
                if best != *a {
                    *a = best;
                    changed = true;
                }
            }
            let mut sums = vec![[0f64; 4]; centers.len()];
            for ((a, p), w) in assign.iter().zip(&points).zip(&sample_weight) {
                let s = &mut sums[*a];
                s[0] += w * f64::from(p[0]);
                s[1] += w * f64::from(p[1]);
                s[2] += w * f64::from(p[2]);
                s[3] += w;
            }
            for (c, s) in centers.iter_mut().zip(&sums) {
                if s[3] > 0.0 {
                    *c = [
                        (s[0] / s[3]) as f32,
                        (s[1] / s[3]) as f32,
                        (s[2] / s[3]) as f32,
                    ];
                }
            }
            if !changed {
                break;
            }
        }
        // The palette colour of a cluster is the mean RGB of its members (no inverse transform).
        let mut sums = vec![[0f64; 4]; centers.len()];
        for ((a, c), w) in assign.iter().zip(&sample_rgb).zip(&sample_weight) {
            let s = &mut sums[*a];
            for i in 0..3 {
                s[i] += w * f64::from(c[i]);
            }
            s[3] += w;
        }
        let mut colors: Vec<[u8; 3]> = sums
            .iter()
            .filter(|s| s[3] > 0.0)
            .map(|s| {
                rgb_u8([
                    (s[0] / s[3]) as f32,
                    (s[1] / s[3]) as f32,
                    (s[2] / s[3]) as f32,
                ])
            })
            .collect();
        light_to_dark(&mut colors);
        Ok(Self::from_colors(colors, space))
    }

    /// This palette grown to exactly `k` distinct colours where k-means found fewer: the
    /// colours of `rgb` (an image) farthest from the palette first, then greys; light to dark.
    pub fn with_exactly(self, k: usize, rgb: &[u8]) -> Self {
        let mut colors = self.colors;
        if colors.len() >= k {
            return Self::from_colors(colors, self.space);
        }
        let n = rgb.len() / 3;
        let stride = n.div_ceil(MAX_SAMPLES).max(1);
        let samples: Vec<[u8; 3]> = rgb
            .chunks_exact(3)
            .step_by(stride)
            .map(|p| [p[0], p[1], p[2]])
            .collect();
        while colors.len() < k {
            let farthest = samples
                .iter()
                .map(|&c| {
                    (
                        colors
                            .iter()
                            .map(|&p| rgb_dist2(p, c))
                            .min()
                            .unwrap_or(i32::MAX),
                        c,
                    )
                })
                .max_by(|a, b| a.0.cmp(&b.0).then(b.1.cmp(&a.1)));
            match farthest {
                Some((d, c)) if d > 0 => colors.push(c),
                _ => break,
            }
        }
        // Fewer distinct colours in the image than k: greys, halving the gaps (0, 255, 128, …).
        let mut greys: Vec<u8> = vec![0, 255];
        let mut step = 128u16;
        while step > 0 {
            greys.extend((step..256).step_by(2 * step as usize).map(|v| v as u8));
            step /= 2;
        }
        for g in greys {
            if colors.len() >= k {
                break;
            }
            if !colors.contains(&[g, g, g]) {
                colors.push([g, g, g]);
            }
        }
        light_to_dark(&mut colors);
        Self::from_colors(colors, self.space)
    }

    /// The palette with its colours replaced by `colors` (same length), sorted light to dark
    /// again, and where each old index went (a colour that is a pen keeps its widths).
    pub fn recolored(&self, colors: &[[u8; 3]]) -> (Self, Vec<usize>) {
        let mut order: Vec<usize> = (0..colors.len()).collect();
        order.sort_by(|&a, &b| light_first(colors[a], colors[b]).then(a.cmp(&b)));
        let mut moved = vec![0; colors.len()];
        for (new, &old) in order.iter().enumerate() {
            moved[old] = new;
        }
        let sorted = order.iter().map(|&i| colors[i]).collect();
        let pens = self.pens.as_ref().map(|p| {
            Box::new(PenWidths {
                widths: order
                    .iter()
                    .map(|&i| p.widths.get(i).cloned().unwrap_or_default())
                    .collect(),
                drawer: p.drawer.clone(),
            })
        });
        (
            Self {
                pens,
                ..Self::from_colors(sorted, self.space)
            },
            moved,
        )
    }

    /// Number of colours.
    pub fn len(&self) -> usize {
        self.colors.len()
    }

    /// `true` when the palette has no colour.
    pub fn is_empty(&self) -> bool {
        self.colors.is_empty()
    }

    /// Index of the palette colour nearest to `c` in the palette's space among those a stroke
    /// of `width_px` may take ([`Palette::allows`]).
    pub fn snap(&self, c: [u8; 3], width_px: f32) -> usize {
        if self.pens.is_none() {
            return nearest(&self.coords, to_space(c, self.space));
        }
        self.nearest(c, 1, width_px).first().copied().unwrap_or(0)
    }

    /// Indices of the `m` palette colours nearest to `c` in the palette's space among those a
    /// stroke of `width_px` may take, nearest first (ties by index).
    pub fn nearest(&self, c: [u8; 3], m: usize, width_px: f32) -> Vec<usize> {
        let p = to_space(c, self.space);
        let mut by: Vec<(f32, usize)> = self
            .coords
            .iter()
            .enumerate()
            .filter(|(i, _)| self.allows(*i, width_px))
            .map(|(i, q)| (dist2(*q, p), i))
            .collect();
        by.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        by.into_iter().take(m).map(|(_, i)| i).collect()
    }
}

/// The palette order: lighter (CIELAB L) first, then by RGB.
fn light_first(a: [u8; 3], b: [u8; 3]) -> std::cmp::Ordering {
    rgb_to_lab(b)[0]
        .total_cmp(&rgb_to_lab(a)[0])
        .then(a.cmp(&b))
}

/// Sorts colours light to dark and drops repeats.
fn light_to_dark(colors: &mut Vec<[u8; 3]>) {
    colors.sort_by(|a, b| light_first(*a, *b));
    colors.dedup();
}

/// Where each palette colour shows in a painting: per colour and channel, a histogram of the
/// photo's values under it, weighted by how much of the colour shows there.
#[derive(Debug, Clone)]
pub struct Visibility {
    hist: Vec<[[u64; 256]; 3]>,
}

impl Visibility {
    /// Empty histograms for a palette of `k` colours.
    pub fn new(k: usize) -> Self {
        Self {
            hist: vec![[[0; 256]; 3]; k],
        }
    }

    /// Steps a pixel's importance weight ([`crate::importance`]) counts in, per unit of weight.
    pub const WEIGHT_STEPS: f32 = 16.0;

    /// A pixel's importance weight as a whole number of [`Self::WEIGHT_STEPS`] (0 for a
    /// missing weight or one that is not a positive number).
    pub fn weight_units(weight: Option<f32>) -> u64 {
        weight
            .filter(|w| w.is_finite() && *w > 0.0)
            .map_or(0, |w| (w * Self::WEIGHT_STEPS).round() as u64)
    }

    /// Palette colour `color` shows with `weight` over a pixel where the photo is `photo`.
    pub fn add(&mut self, color: usize, photo: [u8; 3], weight: u64) {
        if let Some(h) = self.hist.get_mut(color) {
            for c in 0..3 {
                h[c][usize::from(photo[c])] += weight;
            }
        }
    }

    /// For each colour of a palette of pens, the pen of the drawer that would paint best where
    /// the colour shows — least absolute error over the photo's values there, a pen at every
    /// width the colour is drawn at and no other colour of the palette — or `None` where it
    /// never shows (or for a palette that is not of pens). The colour itself when no other
    /// pen does better.
    pub fn best_pens(&self, palette: &Palette) -> Vec<Option<[u8; 3]>> {
        let Some(pens) = &palette.pens else {
            return vec![None; self.hist.len()];
        };
        let error = |h: &[[u64; 256]; 3], c: [u8; 3]| -> u64 {
            (0..3)
                .map(|ch| {
                    h[ch]
                        .iter()
                        .enumerate()
                        .map(|(v, &n)| n * u64::from((v as u8).abs_diff(c[ch])))
                        .sum::<u64>()
                })
                .sum()
        };
        self.hist
            .iter()
            .enumerate()
            .map(|(i, h)| {
                let own = *palette.colors.get(i)?;
                if h[0].iter().all(|&n| n == 0) {
                    return None;
                }
                let widths = pens.widths.get(i)?;
                let mut best = (error(h, own), own);
                for d in &pens.drawer {
                    let fits = widths.iter().all(|w| {
                        pens.drawer.contains(&DrawerPen {
                            rgb: d.rgb,
                            width_px: *w,
                        })
                    });
                    if d.rgb == own || !fits || palette.colors.contains(&d.rgb) {
                        continue;
                    }
                    let e = error(h, d.rgb);
                    if e < best.0 {
                        best = (e, d.rgb);
                    }
                }
                Some(best.1)
            })
            .collect()
    }

    /// For each colour, the weighted per-channel median of the photo where it shows — the
    /// colour that minimises the painting's absolute error there — or `None` where it never
    /// shows.
    pub fn medians(&self) -> Vec<Option<[u8; 3]>> {
        self.hist
            .iter()
            .map(|h| {
                let total: u64 = h[0].iter().sum();
                (total > 0).then(|| {
                    let median = |ch: &[u64; 256]| {
                        let mut acc = 0u64;
                        ch.iter()
                            .position(|&v| {
                                acc += v;
                                2 * acc >= total
                            })
                            .unwrap_or(255) as u8
                    };
                    [median(&h[0]), median(&h[1]), median(&h[2])]
                })
            })
            .collect()
    }
}

fn to_space(c: [u8; 3], space: ColorSpace) -> [f32; 3] {
    match space {
        ColorSpace::Rgb => rgb_f32(c),
        ColorSpace::Lab => {
            let l: Lab = rgb_to_lab(c);
            l
        }
    }
}

fn nearest(centers: &[[f32; 3]], p: [f32; 3]) -> usize {
    let mut best = (f32::INFINITY, 0);
    for (i, c) in centers.iter().enumerate() {
        let d = dist2(*c, p);
        if d < best.0 {
            best = (d, i);
        }
    }
    best.1
}

/// The weight of pixel `i`: its entry of `weights`, 0 where it has none or a weight that is
/// not a positive number.
fn pixel_weight(weights: &[f32], i: usize) -> f64 {
    weights
        .get(i)
        .copied()
        .filter(|w| w.is_finite() && *w > 0.0)
        .map_or(0.0, f64::from)
}

/// k-means++ over weighted points: the first centre uniformly when every weight is 1 (the
/// paper's k-means), else with probability ∝ weight; each next one with probability ∝
/// weight × squared distance to the nearest centre.
fn kmeans_pp(points: &[[f32; 3]], weights: &[f64], k: usize, rng: &mut Rng) -> Vec<[f32; 3]> {
    let first = if weights.iter().all(|&w| w == 1.0) {
        rng.below(points.len())
    } else {
        draw(weights, rng).unwrap_or(0)
    };
    let mut centers = vec![points[first]];
    let mut d2: Vec<f64> = points
        .iter()
        .zip(weights)
        .map(|(p, w)| w * f64::from(dist2(*p, centers[0])))
        .collect();
    while centers.len() < k {
        let Some(pick) = draw(&d2, rng) else {
            break; // fewer distinct colours than k
        };
        let c = points[pick];
        centers.push(c);
        for ((d, p), w) in d2.iter_mut().zip(points).zip(weights) {
            *d = d.min(w * f64::from(dist2(*p, c)));
        }
    }
    centers
}

/// An index drawn with probability ∝ its mass, or `None` when the masses sum to 0.
fn draw(mass: &[f64], rng: &mut Rng) -> Option<usize> {
    let total: f64 = mass.iter().sum();
    if total <= 0.0 {
        return None;
    }
    let mut target = rng.unit_f64() * total;
    let mut pick = mass.len() - 1;
    for (i, d) in mass.iter().enumerate() {
        if target < *d {
            pick = i;
            break;
        }
        target -= d;
    }
    Some(pick)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_tone(n: usize) -> Vec<u8> {
        (0..n)
            .flat_map(|i| {
                if i % 3 == 0 {
                    [250, 10, 10]
                } else {
                    [10, 10, 240]
                }
            })
            .collect()
    }

    #[test]
    fn palette_has_k_colours_and_finds_the_clusters() {
        let mut img = two_tone(3000);
        img.extend((0..1000).flat_map(|_| [20u8, 220, 30]));
        let p = Palette::kmeans(&img, None, 3, ColorSpace::Rgb, 1).unwrap();
        assert_eq!(p.len(), 3);
        for c in [[250, 10, 10], [10, 10, 240], [20, 220, 30]] {
            assert!(p.colors.contains(&c), "{:?} missing from {:?}", c, p.colors);
        }
        let lab = Palette::kmeans(&img, None, 3, ColorSpace::Lab, 1).unwrap();
        assert_eq!(lab.len(), 3);
    }

    #[test]
    fn fewer_distinct_colours_than_k_gives_a_smaller_palette() {
        let p = Palette::kmeans(&two_tone(100), None, 8, ColorSpace::Rgb, 3).unwrap();
        assert_eq!(p.len(), 2);
    }

    #[test]
    fn k_out_of_range_is_an_error() {
        assert!(Palette::kmeans(&two_tone(10), None, 0, ColorSpace::Rgb, 0).is_err());
        assert!(Palette::kmeans(&two_tone(10), None, 257, ColorSpace::Rgb, 0).is_err());
    }

    #[test]
    fn snap_picks_nearest_and_same_seed_same_palette() {
        let img: Vec<u8> = (0..5000u32)
            .flat_map(|i| [(i * 7 % 256) as u8, (i * 13 % 256) as u8, (i % 256) as u8])
            .collect();
        let a = Palette::kmeans(&img, None, 6, ColorSpace::Rgb, 42).unwrap();
        let b = Palette::kmeans(&img, None, 6, ColorSpace::Rgb, 42).unwrap();
        assert_eq!(a, b);
        let light_first: Vec<f32> = a.colors.iter().map(|c| rgb_to_lab(*c)[0]).collect();
        assert!(light_first.windows(2).all(|w| w[0] >= w[1]));
        for (i, c) in a.colors.iter().enumerate() {
            assert_eq!(a.snap(*c, 6.0), i);
        }
    }

    #[test]
    fn exactly_k_colours_even_from_an_image_with_fewer() {
        let img = two_tone(300);
        let p = Palette::kmeans(&img, None, 6, ColorSpace::Rgb, 1)
            .unwrap()
            .with_exactly(6, &img);
        assert_eq!(p.len(), 6);
        let mut distinct = p.colors.clone();
        distinct.dedup();
        assert_eq!(distinct.len(), 6, "{:?}", p.colors);
        assert!(p.colors.contains(&[250, 10, 10]) && p.colors.contains(&[10, 10, 240]));
        let light: Vec<f32> = p.colors.iter().map(|c| rgb_to_lab(*c)[0]).collect();
        assert!(light.windows(2).all(|w| w[0] >= w[1]), "light to dark");
        // A photo's own colours come first: a third colour of the image joins before greys.
        let mut three = two_tone(300);
        three.extend([0u8, 200, 0].repeat(5));
        let p = Palette::kmeans(&three, None, 2, ColorSpace::Rgb, 1)
            .unwrap()
            .with_exactly(3, &three);
        assert_eq!(p.len(), 3);
        assert!(p.colors.contains(&[0, 200, 0]), "{:?}", p.colors);
        // Enough colours already: unchanged.
        let q = Palette::kmeans(&three, None, 3, ColorSpace::Rgb, 1).unwrap();
        assert_eq!(q.clone().with_exactly(3, &three), q);
    }

    #[test]
    fn visibility_medians_and_recolouring() {
        let mut v = Visibility::new(3);
        v.add(0, [10, 20, 30], 1);
        v.add(0, [12, 200, 31], 1);
        v.add(0, [90, 90, 90], 3);
        v.add(1, [5, 5, 5], 255);
        let m = v.medians();
        assert_eq!(m[0], Some([90, 90, 90]), "weights count");
        assert_eq!(m[1], Some([5, 5, 5]));
        assert_eq!(m[2], None, "a colour that never shows");
        let p = Palette::from_colors(vec![[200, 200, 200], [100, 100, 100]], ColorSpace::Rgb);
        let (q, moved) = p.recolored(&[[10, 10, 10], [250, 250, 250]]);
        assert_eq!(q.colors, vec![[250, 250, 250], [10, 10, 10]]);
        assert_eq!(moved, vec![1, 0]);
        assert_eq!(q.snap([20, 20, 20], 6.0), 1);
    }
}
