//! How much each pixel of the photo matters: the weights of the palette's k-means (its
//! samples and its k-means++ seeding), of its refits during refinement, of the choice of the
//! user's pens ([`crate::pen_choice`]) and of the painting error fitted strokes and
//! refinement lower ([`error_weights`]: the same weights as whole numbers).
//!
//! The paper's k-means weighs every pixel the same, so a large background and a large,
//! plain garment take most of the k colours and a small region that a viewer looks at first
//! — a face — loses its colour. With [`PaletteWeights::Subject`] a pixel of stuff weighs 1
//! and a pixel of a thing (an object instance of the scene's masks) weighs
//!
//! ```text
//! w = m · r / mean(r over all things' pixels),   m = max(THING_SHARE, MIN_SUBJECT_SAY · stuff / things),
//! r = 1 + SALIENCY · min(C* / CHROMA_SCALE, 1) + EDGE · min(|∇L*| / EDGE_SCALE, 1)
//! ```
//!
//! - the masks: on average a thing's pixel weighs `m` times a pixel of stuff — the subject is
//!   what the painting draws first and what a viewer recognises. `m` is `THING_SHARE` for a
//!   subject of a fair size (the background keeps most of its say, so the painting as a
//!   whole stays as close to the photo), more for a small one: the things together weigh at
//!   least `MIN_SUBJECT_SAY` times the stuff (`stuff`, `things`: their pixel counts), so a
//!   small subject keeps its colour however large the background around it;
//! - the saliency term is the pixel's colourfulness, its CIELAB chroma `C* = √(a*² + b*²)`:
//!   inside a subject the colourful parts (skin, lips, badges) are what set it apart, while
//!   its large plain parts (a white suit, a grey coat) are near-greys;
//! - the edge term is the gradient of CIELAB lightness (central differences, L* per px):
//!   the eyes, mouth and outlines a subject's detail is made of.
//!
//! Normalising `r` inside the things moves weight from a subject's plain parts to its
//! colourful and detailed ones without moving it between subject and background. A scene
//! without things gives every pixel weight 1: the palette is exactly the paper's k-means.
//! The constants were set on the astronaut (docs/palette.md has the figures).

use crate::color::image_to_lab;
use crate::palette::Visibility;
use crate::params::PaletteWeights;
use crate::scene::Scene;

/// How much more a thing's pixel weighs than a pixel of stuff, on average.
pub const THING_SHARE: f32 = 1.5;
/// The least total weight of the things, as a multiple of the stuff's (½: a third of the
/// palette's say).
pub const MIN_SUBJECT_SAY: f64 = 0.5;
/// What full colourfulness adds to a thing's pixel's raw weight (1 for a plain grey).
pub const SALIENCY: f32 = 12.0;
/// What a full edge adds to a thing's pixel's raw weight.
pub const EDGE: f32 = 6.0;
/// CIELAB chroma at which the saliency term is full.
pub const CHROMA_SCALE: f32 = 20.0;
/// CIELAB lightness gradient (L* per px) at which the edge term is full.
pub const EDGE_SCALE: f32 = 10.0;

/// The weights `mode` gives the pixels of `scene` (row-major, one per pixel), or `None` for
/// [`PaletteWeights::Plain`]: every pixel the same, the paper's k-means.
pub fn palette_weights(scene: &Scene, mode: PaletteWeights) -> Option<Vec<f32>> {
    match mode {
        PaletteWeights::Plain => None,
        PaletteWeights::Subject => Some(subject_weights(scene)),
    }
}

/// The weights `mode` gives the painting error of each pixel of `scene` (row-major), as
/// whole-number multipliers in the units the palette's refits count weights in
/// ([`Visibility::weight_units`]), or `None` for [`PaletteWeights::Plain`]: every pixel
/// counts once, the paper's error. A pixel of stuff counts 1, a thing's pixel `m` (the mask
/// term of the module doc): the subject as a whole, not its colourful and edge pixels — the
/// saliency and edge terms choose colours well but, in the error, they leave a subject's plain
/// parts weighing less than the background and the subject is painted worse (docs/palette.md).
pub fn error_weights(scene: &Scene, mode: PaletteWeights) -> Option<Vec<u32>> {
    if mode == PaletteWeights::Plain {
        return None;
    }
    let is_thing = thing_pixels(scene);
    let things = is_thing.iter().filter(|&&t| t).count();
    let share = subject_share(is_thing.len() - things, things) as f32;
    let units = |w: f32| u32::try_from(Visibility::weight_units(Some(w)).max(1)).unwrap_or(1);
    let (stuff_w, thing_w) = (units(1.0), units(share));
    Some(
        is_thing
            .into_iter()
            .map(|t| if t { thing_w } else { stuff_w })
            .collect(),
    )
}

/// Whether each pixel of `scene` belongs to a thing.
fn thing_pixels(scene: &Scene) -> Vec<bool> {
    let things = scene.thing_ids();
    (0..scene.width_px * scene.height_px)
        .map(|i| scene.panoptic.get(i).is_some_and(|id| things.contains(id)))
        .collect()
}

/// The mask term `m` for `stuff` and `things` pixels.
fn subject_share(stuff: usize, things: usize) -> f64 {
    f64::from(THING_SHARE).max(MIN_SUBJECT_SAY * stuff as f64 / things.max(1) as f64)
}

/// The subject weights of the module doc.
pub fn subject_weights(scene: &Scene) -> Vec<f32> {
    let (w, h) = (scene.width_px, scene.height_px);
    let is_thing = thing_pixels(scene);
    let lab = image_to_lab(&scene.image);
    let l_at = |x: usize, y: usize| lab[y * w + x][0];
    // The raw weight of each thing's pixel, `None` for stuff.
    let raw: Vec<Option<f32>> = (0..w * h)
        .map(|i| {
            if !is_thing[i] {
                return None;
            }
            let (x, y) = (i % w, i / w);
            let [_, a, b] = lab[i];
            let chroma = a.hypot(b);
            let dx = (l_at((x + 1).min(w - 1), y) - l_at(x.saturating_sub(1), y)) / 2.0;
            let dy = (l_at(x, (y + 1).min(h - 1)) - l_at(x, y.saturating_sub(1))) / 2.0;
            let edge = dx.hypot(dy);
            Some(
                1.0 + SALIENCY * (chroma / CHROMA_SCALE).min(1.0)
                    + EDGE * (edge / EDGE_SCALE).min(1.0),
            )
        })
        .collect();
    let (sum, count) = raw
        .iter()
        .flatten()
        .fold((0f64, 0usize), |(s, n), &r| (s + f64::from(r), n + 1));
    let mean = if count > 0 { sum / count as f64 } else { 1.0 };
    let share = subject_share(w * h - count, count);
    raw.into_iter()
        .map(|r| r.map_or(1.0, |r| (share * f64::from(r) / mean) as f32))
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::color::rgb_dist2;
    use crate::palette::{ColorSpace, Palette};
    use crate::synthetic;

    #[test]
    fn things_weigh_more_than_stuff_and_plain_weighs_nothing() {
        let scene = synthetic::scene(48, 40);
        assert_eq!(palette_weights(&scene, PaletteWeights::Plain), None);
        let w = palette_weights(&scene, PaletteWeights::Subject).unwrap();
        assert_eq!(w.len(), 48 * 40);
        let things = scene.thing_ids();
        let (mut thing, mut stuff) = (Vec::new(), Vec::new());
        for (i, id) in scene.panoptic.iter().enumerate() {
            if things.contains(id) {
                thing.push(f64::from(w[i]));
            } else {
                stuff.push(w[i]);
            }
        }
        assert!(!thing.is_empty() && !stuff.is_empty());
        assert!(stuff.iter().all(|&v| v == 1.0), "stuff weighs 1");
        let mean = thing.iter().sum::<f64>() / thing.len() as f64;
        let share =
            f64::from(THING_SHARE).max(MIN_SUBJECT_SAY * stuff.len() as f64 / thing.len() as f64);
        assert!(
            (mean - share).abs() < 1e-3 && mean > 1.0,
            "a thing's pixel weighs the subject's share on average: {mean} vs {share}"
        );
        assert!(w.iter().all(|&v| v.is_finite() && v > 0.0));
    }

    #[test]
    fn the_error_weighs_a_things_pixel_by_the_mask_term_and_plain_not_at_all() {
        let scene = synthetic::scene(48, 40);
        assert_eq!(error_weights(&scene, PaletteWeights::Plain), None);
        let w = error_weights(&scene, PaletteWeights::Subject).unwrap();
        let things = scene.thing_ids();
        let n_things = scene
            .panoptic
            .iter()
            .filter(|id| things.contains(id))
            .count();
        let share = subject_share(scene.panoptic.len() - n_things, n_things) as f32;
        assert!(share >= THING_SHARE);
        let units = |v: f32| Visibility::weight_units(Some(v)) as u32;
        for (i, id) in scene.panoptic.iter().enumerate() {
            let want = if things.contains(id) {
                units(share)
            } else {
                units(1.0)
            };
            assert_eq!(w[i], want, "pixel {i}");
        }
        assert!(units(share) > units(1.0));
    }

    #[test]
    fn colour_and_edges_weigh_more_inside_a_thing() {
        // One thing over the whole 6×1 image: grey, grey, red, red, grey, grey.
        let mut scene = synthetic::scene(6, 1);
        let id = scene.segments[0].id;
        scene.segments[0].is_thing = true;
        scene.panoptic = vec![id; 6];
        scene.image = [
            [128u8; 3],
            [128; 3],
            [220, 20, 20],
            [220, 20, 20],
            [128; 3],
            [128; 3],
        ]
        .concat();
        let w = subject_weights(&scene);
        assert!(w[2] > 5.0 * w[0], "colourful: {w:?}");
        assert!(w[1] > w[0], "next to an edge: {w:?}");
    }

    #[test]
    fn a_scene_without_things_weighs_every_pixel_the_same() {
        let mut scene = synthetic::scene(20, 16);
        for s in &mut scene.segments {
            s.is_thing = false;
        }
        let w = subject_weights(&scene);
        assert!(w.iter().all(|&v| v == 1.0));
    }

    /// A `w × w` scene of stuff, two greys side by side, with a small red thing of `side ×
    /// side` px in the grey's middle (`side` 0: no thing).
    pub(crate) fn red_on_grey(w: usize, side: usize) -> Scene {
        let mut scene = synthetic::scene(w, w);
        let lo = w / 2 - side / 2;
        let inside =
            |x: usize, y: usize| (lo..lo + side).contains(&x) && (lo..lo + side).contains(&y);
        scene.image.clear();
        scene.panoptic.clear();
        for y in 0..w {
            for x in 0..w {
                let (rgb, id) = if inside(x, y) {
                    ([220u8, 30, 30], 1)
                } else if x < w / 2 {
                    ([110; 3], 2)
                } else {
                    ([150; 3], 3)
                };
                scene.image.extend(rgb);
                scene.panoptic.push(id);
            }
        }
        scene
    }

    #[test]
    fn the_palette_keeps_a_small_important_colour_that_plain_k_means_drops() {
        let scene = red_on_grey(60, 4);
        let red = |p: &Palette| {
            p.colors
                .iter()
                .any(|&c| rgb_dist2(c, [220, 30, 30]) < 30 * 30)
        };
        let w = subject_weights(&scene);
        for space in ColorSpace::ALL {
            let plain = Palette::kmeans(&scene.image, None, 2, space, 0).unwrap();
            let subject = Palette::kmeans(&scene.image, Some(&w), 2, space, 0).unwrap();
            assert!(
                !red(&plain),
                "{space}: plain k-means keeps the greys: {:?}",
                plain.colors
            );
            assert!(
                red(&subject),
                "{space}: the subject's red is kept: {:?}",
                subject.colors
            );
        }
    }

    #[test]
    fn without_things_the_weighted_palette_is_plain_k_means() {
        let mut scene = synthetic::scene(40, 30);
        for s in &mut scene.segments {
            s.is_thing = false;
        }
        let w = subject_weights(&scene);
        for space in ColorSpace::ALL {
            assert_eq!(
                Palette::kmeans(&scene.image, Some(&w), 5, space, 7).unwrap(),
                Palette::kmeans(&scene.image, None, 5, space, 7).unwrap()
            );
        }
    }
}
