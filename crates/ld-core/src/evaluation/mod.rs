//! Order quality, measured: a plan replayed against its scene in one pass, with
//! the partial canvases scored at checkpoints.
//!
//! One module per metric family, each with its precise definition in its doc:
//! [`progress`] (MAE / SSIM / PSNR curves, whole canvas and things only, and their areas;
//! MAE inside and outside the things' masks), [`face`] (when a face detector finds the
//! photo's face in the partial painting; the detector itself runs outside ld-core),
//! [`silhouette`] (silhouette-first share), [`things_first`], [`locality`] (steps between
//! consecutive strokes), [`raster`] (raster monotonicity), [`robot_cost`] (pen-up travel,
//! colour changes, overdraw). [`replay`] draws the plan once and hands each checkpoint's
//! canvas and coverage to the metrics; [`evaluate`] puts them together.

pub mod checkpoints;
pub mod face;
pub mod locality;
pub mod progress;
pub mod raster;
pub mod replay;
pub mod robot_cost;
pub mod silhouette;
#[cfg(test)]
pub(crate) mod test_support;
pub mod things_first;

use serde::Serialize;

use crate::error::{CoreError, Result};
use crate::plan::{CanvasSize, Plan};
use crate::render::RgbImage;
use crate::scene::Scene;

pub use checkpoints::{DEFAULT_CHECKPOINTS, strokes_at};
pub use face::{FaceBox, FaceOnset, FaceStatus};
pub use locality::Locality;
pub use progress::{CurvePoint, ImageScore, ProgressCurve, SubjectBackground, SubjectPoint};
pub use raster::RasterMonotonicity;
pub use robot_cost::RobotCost;
pub use silhouette::SilhouetteFirst;
pub use things_first::ThingsFirst;

/// Default width of the things' boundary band (px).
pub const DEFAULT_BAND_PX: f32 = 4.0;
/// Default fraction of the strokes that counts as "early" for the first-shares.
pub const DEFAULT_EARLY_FRACTION: f64 = 0.25;

/// Why LPIPS is absent from an evaluation made in Rust.
pub const LPIPS_NOTE: &str = "LPIPS needs a pretrained network's weights, which cannot be \
downloaded here; ldcore.eval(plan, scene, lpips=True) computes it with the models extra \
(torch) from local weights (ldcore.lpips)";

/// Why the face onset is absent from an evaluation made in ld-core alone.
pub const FACE_NOTE: &str = "the face detector runs in the perception sidecar: ld-cli eval / \
compare and ldcore.eval measure the face onset";

/// What to measure and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalParams {
    /// Width of the things' boundary band (px), for the silhouette-first share.
    pub band_px: f32,
    /// Fraction of the strokes counted as early (silhouette-first and things-first shares).
    pub early_fraction: f64,
    /// Fractions of the strokes after which the canvas is scored (sorted on use; 1 is added
    /// when missing, for the final figures).
    pub checkpoints: Vec<f64>,
    /// Height of a row band for raster monotonicity (px); `None`: the plan's median stroke
    /// width.
    pub row_band_px: Option<f64>,
    /// Canvas mm per px for the robot-facing figures; `None` leaves the mm figures out.
    pub mm_per_px: Option<f64>,
}

impl Default for EvalParams {
    fn default() -> Self {
        Self {
            band_px: DEFAULT_BAND_PX,
            early_fraction: DEFAULT_EARLY_FRACTION,
            checkpoints: DEFAULT_CHECKPOINTS.to_vec(),
            row_band_px: None,
            mm_per_px: None,
        }
    }
}

impl EvalParams {
    /// Checks every parameter; a failure names it.
    pub fn validate(&self) -> Result<()> {
        if !(self.band_px.is_finite() && self.band_px > 0.0 && self.band_px <= 1000.0) {
            return Err(CoreError::param(
                "band_px",
                format!("must be in (0, 1000], got {}", self.band_px),
            ));
        }
        let fraction = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 && v <= 1.0 {
                Ok(())
            } else {
                Err(CoreError::param(
                    name,
                    format!("must be in (0, 1], got {v}"),
                ))
            }
        };
        fraction("early_fraction", self.early_fraction)?;
        if self.checkpoints.is_empty() {
            return Err(CoreError::param(
                "checkpoints",
                "needs at least one fraction",
            ));
        }
        for &c in &self.checkpoints {
            fraction("checkpoints", c)?;
        }
        if let Some(b) = self.row_band_px.filter(|b| !(b.is_finite() && *b >= 0.0)) {
            return Err(CoreError::param(
                "row_band_px",
                format!("must be a number >= 0, got {b}"),
            ));
        }
        if let Some(k) = self.mm_per_px.filter(|k| !(k.is_finite() && *k > 0.0)) {
            return Err(CoreError::param(
                "mm_per_px",
                format!("must be a positive number, got {k}"),
            ));
        }
        Ok(())
    }
}

/// Everything measured of one plan (serialised as `ld-cli eval --json` prints it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Strokes in the plan (N).
    pub strokes: usize,
    pub canvas: CanvasSize,
    /// The parameters measured with.
    pub params: EvalParams,
    /// Partial canvases against the photo.
    pub progress: ProgressCurve,
    /// The same over the things' masks only; `null` without things.
    pub progress_things: Option<ProgressCurve>,
    /// MAE inside / outside the things' masks at each checkpoint; `null` without things.
    pub subject_background: Option<SubjectBackground>,
    /// The finished painting's MAE inside the things' masks; `null` without things.
    pub subject_mae: Option<f64>,
    /// The finished painting's MAE outside the things' masks; `null` without things.
    pub background_mae: Option<f64>,
    /// When a face detector finds the photo's face ([`face`]).
    pub face: FaceOnset,
    pub silhouette_first: SilhouetteFirst,
    pub things_first: ThingsFirst,
    pub locality: Locality,
    pub raster_monotonicity: RasterMonotonicity,
    pub robot: RobotCost,
    /// The finished painting against the photo.
    pub final_mae: f64,
    pub final_ssim: f64,
    /// LPIPS of the finished painting; `null` unless computed (Python, models extra).
    pub lpips: Option<f64>,
    /// Why `lpips` is `null`, or which weights computed it.
    pub lpips_note: String,
}

/// A canvas kept at a checkpoint.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub fraction: f64,
    pub strokes: usize,
    pub image: RgbImage,
}

/// Evaluates `plan` against `scene` (see the module doc).
pub fn evaluate(plan: &Plan, scene: &Scene, params: &EvalParams) -> Result<Evaluation> {
    evaluate_keeping(plan, scene, params, &[]).map(|(e, _)| e)
}

fn median_width(plan: &Plan) -> f64 {
    let mut w: Vec<f64> = plan.strokes.iter().map(|s| f64::from(s.width_px)).collect();
    w.sort_by(f64::total_cmp);
    locality::quantile(&w, 0.5)
}

/// [`evaluate`], also keeping the canvases at the checkpoints whose fraction is in `keep`.
pub fn evaluate_keeping(
    plan: &Plan,
    scene: &Scene,
    params: &EvalParams,
    keep: &[f64],
) -> Result<(Evaluation, Vec<Snapshot>)> {
    evaluate_inner(plan, scene, params, keep, None).map(|(e, shots, _)| (e, shots))
}

/// An evaluation, its kept snapshots and the `(fraction, strokes)` of the partial paintings a
/// face detector was shown, in drawing order.
pub type Shown = (Evaluation, Vec<Snapshot>, Vec<(f64, usize)>);

/// What a face detector is shown while the plan is replayed: the photo first, then the partial
/// painting at each point of [`face::face_counts`], each image the detector's to keep.
pub type ShowFace<'a> = &'a mut dyn FnMut(RgbImage);

/// [`evaluate_keeping`], showing `faces` (when given) the photo and the partial paintings as
/// they are drawn; also returns the `(fraction, strokes)` of the paintings shown.
fn evaluate_inner(
    plan: &Plan,
    scene: &Scene,
    params: &EvalParams,
    keep: &[f64],
    mut faces: Option<ShowFace<'_>>,
) -> Result<Shown> {
    params.validate()?;
    let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
    if (w, h) != (scene.width_px, scene.height_px) {
        return Err(CoreError::param(
            "scene",
            format!(
                "the plan's canvas is {w}x{h} px but the scene is {}x{} px (not the plan's scene)",
                scene.width_px, scene.height_px
            ),
        ));
    }
    let n = plan.strokes.len();
    if n == 0 {
        return Err(CoreError::param("plan", "has no strokes to evaluate"));
    }
    let mut fractions = params.checkpoints.clone();
    fractions.push(1.0);
    fractions.push(params.early_fraction);
    fractions.extend(keep.iter().copied().filter(|f| *f > 0.0 && *f <= 1.0));
    let face_fractions = if faces.is_some() {
        face::face_fractions()
    } else {
        Vec::new()
    };
    fractions.extend_from_slice(&face_fractions);
    fractions.sort_by(f64::total_cmp);
    fractions.dedup();
    let mut counts: Vec<usize> = fractions.iter().map(|&f| strokes_at(f, n)).collect();
    counts.dedup();

    let things = scene.thing_ids();
    let thing_mask: Vec<bool> = scene
        .panoptic
        .iter()
        .map(|id| things.contains(id))
        .collect();
    let has_things = thing_mask.iter().any(|&m| m);
    let scorer = progress::Scorer::new(&scene.image, w, h, has_things.then_some(&thing_mask[..]));
    let band = silhouette::boundary_band(scene, params.band_px);
    let early = strokes_at(params.early_fraction, n);

    let blank = plan.paper_rgb().repeat(w * h);
    let (blank_all, blank_things) = scorer.score(&blank);
    let mut curve = Vec::new();
    let mut curve_things = Vec::new();
    let mut subject_points = Vec::new();
    let mut final_subject = None;
    let mut silhouette_first = None;
    let mut snapshots = Vec::new();
    let mut face_points = Vec::new();
    let mut final_score = None;
    if let Some(show) = faces.as_mut() {
        show(RgbImage {
            width_px: w,
            height_px: h,
            data: scene.image.clone(),
        });
    }
    let replayed = replay::replay((&plan.strokes, plan.paper_rgb()), w, h, &counts, |c| {
        // Every fraction that lands on this count (several may, on a short plan).
        let here: Vec<f64> = fractions
            .iter()
            .copied()
            .filter(|&f| strokes_at(f, n) == c.strokes)
            .collect();
        let wanted = |list: &[f64]| here.iter().any(|f| list.contains(f));
        let score =
            (wanted(&params.checkpoints) || c.strokes == n).then(|| scorer.score(&c.image.data));
        if let Some((all, masked)) = score {
            let background = scorer.background_mae(&c.image.data);
            let subject = masked.zip(background).map(|(m, b)| (m.mae, b));
            if c.strokes == n {
                final_subject = subject;
            }
            for &f in here.iter().filter(|f| params.checkpoints.contains(f)) {
                if let Some((subject_mae, background_mae)) = subject {
                    subject_points.push(SubjectPoint {
                        fraction: f,
                        strokes: c.strokes,
                        subject_mae,
                        background_mae,
                    });
                }
                curve.push(CurvePoint {
                    fraction: f,
                    strokes: c.strokes,
                    score: all,
                });
                if let Some(m) = masked {
                    curve_things.push(CurvePoint {
                        fraction: f,
                        strokes: c.strokes,
                        score: m,
                    });
                }
            }
            if c.strokes == n {
                final_score = Some(all);
            }
        }
        if c.strokes == early {
            silhouette_first = Some(silhouette::silhouette_first(
                &band,
                c.coverage,
                params.band_px,
                params.early_fraction,
                early,
            ));
        }
        // The canvas goes to its last user; earlier ones get a copy.
        let kept: Vec<f64> = here.iter().copied().filter(|f| keep.contains(f)).collect();
        let shown: Vec<f64> = here
            .iter()
            .copied()
            .filter(|f| face_fractions.contains(f))
            .collect();
        let mut image = c.image;
        let mut users = kept.len() + shown.len();
        let mut next_image = || {
            users -= 1;
            if users == 0 {
                RgbImage {
                    data: std::mem::take(&mut image.data),
                    ..image
                }
            } else {
                image.clone()
            }
        };
        for f in kept {
            snapshots.push(Snapshot {
                fraction: f,
                strokes: c.strokes,
                image: next_image(),
            });
        }
        if let Some(show) = faces.as_mut() {
            for f in shown {
                face_points.push((f, c.strokes));
                show(next_image());
            }
        }
    })?;
    let final_score = final_score.unwrap_or(blank_all);
    let silhouette_first = silhouette_first.unwrap_or_else(|| {
        silhouette::silhouette_first(&band, &[], params.band_px, params.early_fraction, early)
    });
    let row_band_px = params.row_band_px.unwrap_or_else(|| median_width(plan));
    let evaluation = Evaluation {
        strokes: n,
        canvas: plan.meta.canvas,
        params: params.clone(),
        progress: ProgressCurve::new(blank_all, curve),
        progress_things: blank_things.map(|b| ProgressCurve::new(b, curve_things)),
        subject_background: final_subject.map(|(subject_mae, background_mae)| SubjectBackground {
            points: subject_points,
            subject_mae,
            background_mae,
        }),
        subject_mae: final_subject.map(|s| s.0),
        background_mae: final_subject.map(|s| s.1),
        face: FaceOnset::not_measured(FACE_NOTE),
        silhouette_first,
        things_first: things_first::things_first(
            &plan.strokes,
            scene,
            params.early_fraction,
            early,
        ),
        locality: locality::locality(&plan.strokes, w, h),
        raster_monotonicity: raster::raster_monotonicity(&plan.strokes, row_band_px),
        robot: robot_cost::robot_cost(&plan.strokes, params.mm_per_px, replayed.overdraw_max),
        final_mae: final_score.mae,
        final_ssim: final_score.ssim,
        lpips: None,
        lpips_note: LPIPS_NOTE.to_string(),
    };
    Ok((evaluation, snapshots, face_points))
}

/// [`evaluate_keeping`], showing a face detector the photo and then the partial painting after
/// every 1 % of the strokes ([`face::face_counts`]) as they are drawn, each image `show`'s to
/// keep: a detector in another process can work while the plan is replayed. Returns the
/// `(fraction, strokes)` of the paintings shown, in drawing order; the caller sets
/// [`Evaluation::face`] from [`face::onset_at`] with the detector's boxes (or
/// [`FaceOnset::no_detector`]).
pub fn evaluate_showing_faces(
    plan: &Plan,
    scene: &Scene,
    params: &EvalParams,
    keep: &[f64],
    show: ShowFace<'_>,
) -> Result<Shown> {
    evaluate_inner(plan, scene, params, keep, Some(show))
}

/// [`evaluate_showing_faces`] with the images collected ([`face::FaceFrames`]: the photo and
/// the partial painting after every 1 % of the strokes); the snapshots are those of `keep`
/// only. The caller runs the detector and sets [`Evaluation::face`] from
/// [`face::FaceFrames::onset`] (or [`FaceOnset::no_detector`]).
pub fn evaluate_for_faces(
    plan: &Plan,
    scene: &Scene,
    params: &EvalParams,
    keep: &[f64],
) -> Result<(Evaluation, Vec<Snapshot>, face::FaceFrames)> {
    let mut images = Vec::with_capacity(face::FACE_POINTS + 1);
    let (evaluation, kept, points) =
        evaluate_showing_faces(plan, scene, params, keep, &mut |im| images.push(im))?;
    Ok((evaluation, kept, face::FaceFrames { images, points }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PlanParams, plan_scene, synthetic};

    #[test]
    fn a_plan_evaluated_against_its_scene() {
        let scene = synthetic::scene(96, 80);
        let params = PlanParams {
            n: 400,
            k: Some(4),
            ..PlanParams::default()
        };
        let painting = plan_scene(&scene, &params, &mut |_, _, _| {}).unwrap();
        let e = evaluate(&painting.plan, &scene, &EvalParams::default()).unwrap();
        assert_eq!(e.strokes, 400);
        let counts: Vec<usize> = e.progress.points.iter().map(|p| p.strokes).collect();
        assert_eq!(counts, vec![10, 20, 40, 100, 200, 400]);
        // The final figures are the planner's own.
        assert_eq!(
            e.final_mae,
            crate::metrics::mae(&painting.image.data, &scene.image)
        );
        assert_eq!(
            e.final_ssim,
            crate::metrics::ssim(&painting.image.data, &scene.image, 96, 80)
        );
        // Drawing brings the canvas closer to the photo than the blank canvas.
        assert!(e.final_mae < e.progress.blank.mae);
        assert!(e.progress.mae_area_over_blank < 1.0);
        let things = e.progress_things.as_ref().unwrap();
        assert_eq!(things.points.len(), 6);
        // Layered: the thing comes first.
        assert!(e.things_first.share.unwrap() > 1.5, "{:?}", e.things_first);
        assert!(
            e.silhouette_first.share.unwrap() > 1.0,
            "{:?}",
            e.silhouette_first
        );
        assert!(e.locality.median_step < 0.2);
        assert_eq!(e.raster_monotonicity.row_band_px, 6.0);
        assert_eq!(e.robot.mm_per_px, None);
        assert!(e.robot.overdraw_max >= 1);
        assert!(e.lpips.is_none());
        // Subject and background: the finished painting's MAE inside and outside the thing.
        let sb = e.subject_background.as_ref().unwrap();
        assert_eq!(sb.points.len(), 6);
        assert_eq!(Some(sb.subject_mae), e.subject_mae);
        assert_eq!(sb.subject_mae, things.points[5].score.mae);
        let thing = scene.thing_ids();
        let outside: Vec<bool> = scene
            .panoptic
            .iter()
            .map(|id| !thing.contains(id))
            .collect();
        let (mut sum, mut count) = (0u64, 0u64);
        for ((p, q), &o) in painting
            .image
            .data
            .chunks(3)
            .zip(scene.image.chunks(3))
            .zip(&outside)
        {
            if o {
                sum += p
                    .iter()
                    .zip(q)
                    .map(|(a, b)| u64::from(a.abs_diff(*b)))
                    .sum::<u64>();
                count += 3;
            }
        }
        assert!((e.background_mae.unwrap() - sum as f64 / count as f64).abs() < 1e-9);
        assert_eq!(e.face.status, FaceStatus::NotMeasured);
        let json = serde_json::to_value(&e).unwrap();
        assert!(json["progress"]["points"][0]["mae"].is_number());
        assert!(json["lpips"].is_null());
    }

    #[test]
    fn a_plan_of_another_scene_and_bad_parameters_are_refused() {
        let scene = synthetic::scene(40, 30);
        let params = PlanParams {
            n: 50,
            ..PlanParams::default()
        };
        let plan = plan_scene(&scene, &params, &mut |_, _, _| {}).unwrap().plan;
        let other = synthetic::scene(30, 40);
        let e = evaluate(&plan, &other, &EvalParams::default()).unwrap_err();
        assert!(e.to_string().contains("40x30"), "{e}");
        for bad in [
            EvalParams {
                band_px: 0.0,
                ..EvalParams::default()
            },
            EvalParams {
                checkpoints: vec![0.5, 1.5],
                ..EvalParams::default()
            },
            EvalParams {
                mm_per_px: Some(-1.0),
                ..EvalParams::default()
            },
        ] {
            assert!(matches!(
                evaluate(&plan, &scene, &bad),
                Err(CoreError::InvalidParameter { .. })
            ));
        }
        let (_, shots) =
            evaluate_keeping(&plan, &scene, &EvalParams::default(), &[0.1, 1.0]).unwrap();
        assert_eq!(
            shots.iter().map(|s| s.strokes).collect::<Vec<_>>(),
            vec![5, 50]
        );
        let (e, shots, frames) =
            evaluate_for_faces(&plan, &scene, &EvalParams::default(), &[0.1]).unwrap();
        assert_eq!(shots.iter().map(|s| s.strokes).collect::<Vec<_>>(), vec![5]);
        assert_eq!(frames.images.len(), 101);
        assert_eq!(frames.images[0].data, scene.image);
        assert_eq!(frames.points[0], (0.01, 1));
        assert_eq!(frames.points[99], (1.0, 50));
        assert_eq!(frames.points[49], (0.5, 25));
        // The finished painting is the last frame.
        let (_, last) = evaluate_keeping(&plan, &scene, &EvalParams::default(), &[1.0]).unwrap();
        assert_eq!(frames.images[100].data, last[0].image.data);
        assert_eq!(e.face.status, FaceStatus::NotMeasured);
        assert!(frames.onset(&[Vec::new()]).is_err());
    }

    #[test]
    fn the_detector_is_shown_the_photo_then_each_percent_as_it_is_drawn() {
        let scene = synthetic::scene(40, 30);
        let params = PlanParams {
            n: 250,
            ..PlanParams::default()
        };
        let plan = plan_scene(&scene, &params, &mut |_, _, _| {}).unwrap().plan;
        let eval = EvalParams::default();
        let mut shown = Vec::new();
        // 0.1 is both kept and shown: the snapshot and the shown image are the same canvas.
        let (e, kept, points) =
            evaluate_showing_faces(&plan, &scene, &eval, &[0.1, 0.333], &mut |im| {
                shown.push(im)
            })
            .unwrap();
        assert_eq!(shown.len(), 101);
        assert_eq!(points.len(), 100);
        assert_eq!(shown[0].data, scene.image);
        assert_eq!(
            (points[0], points[9], points[99]),
            ((0.01, 3), (0.1, 25), (1.0, 250))
        );
        assert_eq!(
            kept.iter()
                .map(|s| (s.fraction, s.strokes))
                .collect::<Vec<_>>(),
            vec![(0.1, 25), (0.333, 83)]
        );
        assert_eq!(kept[0].image.data, shown[10].data);
        // Every shown painting is the canvas after its strokes, as evaluate_keeping keeps it.
        let fractions: Vec<f64> = points.iter().map(|p| p.0).collect();
        let (plain, all) = evaluate_keeping(&plan, &scene, &eval, &fractions).unwrap();
        assert_eq!(all.len(), 100);
        for (shot, im) in all.iter().zip(&shown[1..]) {
            assert_eq!(shot.image.data, im.data, "at {}", shot.fraction);
        }
        // Showing the detector changes no figure.
        assert_eq!(plain, e);
        let (_, _, frames) = evaluate_for_faces(&plan, &scene, &eval, &[]).unwrap();
        assert_eq!(frames.points, points);
        assert!(
            frames
                .images
                .iter()
                .zip(&shown)
                .all(|(a, b)| a.data == b.data)
        );
    }
}
