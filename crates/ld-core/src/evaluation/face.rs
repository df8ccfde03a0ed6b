//! Face onset: how early a face detector recognises the photo's face in the partial painting.
//!
//! The detector (BlazeFace short range, run by the perception sidecar or in-process by
//! `ldcore.eval`) looks at the photo and at the partial painting after every 1 % of the
//! strokes ([`face_fractions`]). The photo's face is the detector's best box on the photo.
//! At a point the face is *found* when some box on the partial painting overlaps the photo's
//! face with IoU ≥ [`FACE_IOU_MIN`]. The *face onset* is the smallest fraction after which it
//! is found at every later point, up to the finished painting; `null` when it is not found in
//! the finished painting (`found_at_end` false) or the photo has no face.
//!
//! [`FaceOnset::status`] tells the cases apart: `measured`, `no face in the photo`,
//! `no detector` (the model is not fetched or Python is missing; `why` says which) and
//! `not measured` (the evaluation was asked not to run the detector).

use serde::{Deserialize, Serialize};

use super::checkpoints::strokes_at;
use crate::error::{CoreError, Result};
use crate::render::RgbImage;

/// Least IoU with the photo's face for a box on the painting to count as the face.
pub const FACE_IOU_MIN: f64 = 0.3;
/// Points per plan at which the partial painting is shown to the detector (every 1 %).
pub const FACE_POINTS: usize = 100;

/// A detected face: corners in canvas px and the detector's score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaceBox {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
    pub score: f64,
}

impl FaceBox {
    /// The box from the detector's `[x0, y0, x1, y1, score]`; `None` unless five finite
    /// numbers.
    pub fn from_values(v: &[f64]) -> Option<Self> {
        match v {
            [x0, y0, x1, y1, score] if v.iter().all(|x| x.is_finite()) => Some(Self {
                x0: *x0,
                y0: *y0,
                x1: *x1,
                y1: *y1,
                score: *score,
            }),
            _ => None,
        }
    }

    fn area(&self) -> f64 {
        (self.x1 - self.x0).max(0.0) * (self.y1 - self.y0).max(0.0)
    }

    /// Intersection over union with `other` (0 when either is empty).
    pub fn iou(&self, other: &FaceBox) -> f64 {
        let w = (self.x1.min(other.x1) - self.x0.max(other.x0)).max(0.0);
        let h = (self.y1.min(other.y1) - self.y0.max(other.y0)).max(0.0);
        let inter = w * h;
        let union = self.area() + other.area() - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }
}

/// The fractions of the strokes shown to the detector: 1 %, 2 %, …, 100 %.
pub fn face_fractions() -> Vec<f64> {
    (1..=FACE_POINTS)
        .map(|k| k as f64 / FACE_POINTS as f64)
        .collect()
}

/// Whether the detector ran, and if not why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FaceStatus {
    #[serde(rename = "measured")]
    Measured,
    #[serde(rename = "no face in the photo")]
    NoFaceInPhoto,
    #[serde(rename = "no detector")]
    NoDetector,
    #[serde(rename = "not measured")]
    NotMeasured,
}

/// One point of the detection: strokes drawn, and the best IoU of a box with the photo's face.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FacePoint {
    pub fraction: f64,
    pub strokes: usize,
    /// Best IoU of a detected box with the photo's face (0 when nothing is detected).
    pub iou: f64,
    pub found: bool,
}

/// The face-onset figures (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaceOnset {
    pub status: FaceStatus,
    /// Why the onset is not measured (`null` when it is).
    pub why: Option<String>,
    /// The detector's best box on the photo.
    pub photo_face: Option<FaceBox>,
    /// Smallest fraction after which the face is found at every later point.
    pub face_onset: Option<f64>,
    /// Whether the finished painting shows the face; `null` unless measured.
    pub found_at_end: Option<bool>,
    pub iou_min: f64,
    pub points: Vec<FacePoint>,
}

impl FaceOnset {
    fn unmeasured(status: FaceStatus, why: String) -> Self {
        Self {
            status,
            why: Some(why),
            photo_face: None,
            face_onset: None,
            found_at_end: None,
            iou_min: FACE_IOU_MIN,
            points: Vec::new(),
        }
    }

    /// The detector was asked not to run.
    pub fn not_measured(why: impl Into<String>) -> Self {
        Self::unmeasured(FaceStatus::NotMeasured, why.into())
    }

    /// The detector cannot run here; `why` names the fix.
    pub fn no_detector(why: impl Into<String>) -> Self {
        Self::unmeasured(FaceStatus::NoDetector, why.into())
    }

    /// The onset as a table cell: the fraction, `never` (not found in the finished painting),
    /// `no face` (none in the photo), `no detector`, or `-` (not measured).
    pub fn cell(&self) -> String {
        match (self.status, self.face_onset) {
            (FaceStatus::Measured, Some(f)) => format!("{f:.2}"),
            (FaceStatus::Measured, None) => "never".into(),
            (FaceStatus::NoFaceInPhoto, _) => "no face".into(),
            (FaceStatus::NoDetector, _) => "no detector".into(),
            (FaceStatus::NotMeasured, _) => "-".into(),
        }
    }

    /// The onset from the detector's boxes on the photo and on the partial paintings at
    /// `points` (`(fraction, strokes, boxes)`, in drawing order).
    pub fn measure(photo: &[FaceBox], points: &[(f64, usize, Vec<FaceBox>)]) -> Self {
        let Some(face) = photo
            .iter()
            .copied()
            .max_by(|a, b| a.score.total_cmp(&b.score))
        else {
            return Self::unmeasured(
                FaceStatus::NoFaceInPhoto,
                "no face in the photo".to_string(),
            );
        };
        let points: Vec<FacePoint> = points
            .iter()
            .map(|(fraction, strokes, boxes)| {
                let iou = boxes.iter().map(|b| b.iou(&face)).fold(0.0, f64::max);
                FacePoint {
                    fraction: *fraction,
                    strokes: *strokes,
                    iou,
                    found: iou >= FACE_IOU_MIN,
                }
            })
            .collect();
        let found_at_end = points.last().is_some_and(|p| p.found);
        let first_of_last_run = points.iter().rposition(|p| !p.found).map_or(0, |i| i + 1);
        let face_onset = points
            .get(first_of_last_run)
            .filter(|_| found_at_end)
            .map(|p| p.fraction);
        Self {
            status: FaceStatus::Measured,
            why: None,
            photo_face: Some(face),
            face_onset,
            found_at_end: Some(found_at_end),
            iou_min: FACE_IOU_MIN,
            points,
        }
    }
}

/// What the detector is shown: the photo first, then the partial painting at each point.
#[derive(Debug, Clone)]
pub struct FaceFrames {
    /// The photo, then one partial painting per point.
    pub images: Vec<RgbImage>,
    /// `(fraction, strokes)` of each partial painting, in drawing order.
    pub points: Vec<(f64, usize)>,
}

impl FaceFrames {
    /// The onset from the detector's boxes on [`FaceFrames::images`], one list per image in
    /// the same order ([`onset_at`]).
    pub fn onset(&self, boxes: &[Vec<FaceBox>]) -> Result<FaceOnset> {
        onset_at(&self.points, boxes)
    }
}

/// The onset from the detector's boxes on the photo and the partial paintings at `points`
/// (`(fraction, strokes)`, in drawing order): `boxes[0]` on the photo, `boxes[i]` on the
/// painting at `points[i - 1]`. A detector that answered for another number of images than
/// it was shown (the photo and one per point) is an error.
pub fn onset_at(points: &[(f64, usize)], boxes: &[Vec<FaceBox>]) -> Result<FaceOnset> {
    let Some((photo, paintings)) = boxes
        .split_first()
        .filter(|(_, rest)| rest.len() == points.len())
    else {
        return Err(CoreError::param(
            "face boxes",
            format!(
                "the detector answered for {} images, not the {} it was shown",
                boxes.len(),
                points.len() + 1
            ),
        ));
    };
    let points: Vec<(f64, usize, Vec<FaceBox>)> = points
        .iter()
        .zip(paintings)
        .map(|(&(f, s), b)| (f, s, b.clone()))
        .collect();
    Ok(FaceOnset::measure(photo, &points))
}

/// The stroke counts of [`face_fractions`] on a plan of `n` strokes.
pub fn face_counts(n: usize) -> Vec<(f64, usize)> {
    face_fractions()
        .into_iter()
        .map(|f| (f, strokes_at(f, n)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn b(x0: f64, y0: f64, x1: f64, y1: f64) -> FaceBox {
        FaceBox {
            x0,
            y0,
            x1,
            y1,
            score: 0.9,
        }
    }

    fn at(found: &[Option<FaceBox>]) -> Vec<(f64, usize, Vec<FaceBox>)> {
        found
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let k = i + 1;
                (
                    k as f64 / found.len() as f64,
                    k * 10,
                    f.iter().copied().collect(),
                )
            })
            .collect()
    }

    #[test]
    fn iou_of_boxes() {
        let a = b(0.0, 0.0, 10.0, 10.0);
        assert_eq!(a.iou(&a), 1.0);
        assert_eq!(a.iou(&b(20.0, 0.0, 30.0, 10.0)), 0.0);
        assert!((a.iou(&b(5.0, 0.0, 15.0, 10.0)) - 50.0 / 150.0).abs() < 1e-12);
        assert_eq!(a.iou(&b(3.0, 3.0, 3.0, 9.0)), 0.0);
        assert_eq!(
            FaceBox::from_values(&[1.0, 2.0, 3.0, 4.0, 0.5]).map(|f| f.y1),
            Some(4.0)
        );
        assert!(FaceBox::from_values(&[1.0, 2.0, 3.0]).is_none());
        assert!(FaceBox::from_values(&[1.0, 2.0, 3.0, f64::NAN, 0.5]).is_none());
    }

    #[test]
    fn the_onset_is_the_start_of_the_last_run_of_finds() {
        let face = b(0.0, 0.0, 10.0, 10.0);
        let near = Some(b(1.0, 0.0, 11.0, 10.0)); // IoU 0.82
        // Just over the threshold: 10 x 10 against a box shifted by 5.3 px: IoU ≈ 0.307.
        let edge_box = b(5.3, 0.0, 15.3, 10.0);
        // Just under: shifted by 5.5 px: IoU ≈ 0.29.
        let off_box = b(5.5, 0.0, 15.5, 10.0);
        assert!(edge_box.iou(&face) >= FACE_IOU_MIN);
        assert!(off_box.iou(&face) < FACE_IOU_MIN);
        let (edge, off) = (Some(edge_box), Some(off_box));
        // Found, lost, found again at 60 % and from then on: the onset is 60 %.
        let e = FaceOnset::measure(
            &[face],
            &at(&[None, near, None, off, None, edge, near, near, near, near]),
        );
        assert_eq!(e.status, FaceStatus::Measured);
        assert_eq!(e.face_onset, Some(0.6));
        assert_eq!(e.cell(), "0.60");
        assert_eq!(e.found_at_end, Some(true));
        assert_eq!(e.points.len(), 10);
        assert!(!e.points[3].found && e.points[5].found);
        assert_eq!(e.points[0].iou, 0.0);
        // Found from the first point: the first fraction.
        let e = FaceOnset::measure(&[face], &at(&[near, near]));
        assert_eq!(e.face_onset, Some(0.5));
        // Lost at the end: no onset, and found_at_end says so.
        let e = FaceOnset::measure(&[face], &at(&[near, near, None]));
        assert_eq!((e.face_onset, e.found_at_end), (None, Some(false)));
        // The photo's best box is the face; a weaker one elsewhere does not count.
        let weak = FaceBox {
            score: 0.6,
            ..b(50.0, 50.0, 60.0, 60.0)
        };
        let e = FaceOnset::measure(&[weak, face], &at(&[Some(weak), near]));
        assert_eq!(e.photo_face, Some(face));
        assert_eq!(e.face_onset, Some(1.0));
    }

    #[test]
    fn no_face_and_no_detector_say_so() {
        let e = FaceOnset::measure(&[], &at(&[None]));
        assert_eq!(e.status, FaceStatus::NoFaceInPhoto);
        assert_eq!((e.face_onset, e.found_at_end), (None, None));
        let json = serde_json::to_value(&e).unwrap();
        assert_eq!(json["status"], "no face in the photo");
        assert!(json["face_onset"].is_null());
        let json = serde_json::to_value(FaceOnset::no_detector("run it")).unwrap();
        assert_eq!(json["status"], "no detector");
        assert_eq!(json["why"], "run it");
        assert_eq!(e.cell(), "no face");
        assert_eq!(FaceOnset::no_detector("x").cell(), "no detector");
    }

    #[test]
    fn boxes_are_matched_to_the_photo_and_the_points_shown() {
        let face = b(0.0, 0.0, 10.0, 10.0);
        let points = [(0.5, 5), (1.0, 10)];
        let e = onset_at(&points, &[vec![face], vec![], vec![face]]).unwrap();
        assert_eq!((e.face_onset, e.points[1].strokes), (Some(1.0), 10));
        assert_eq!(e.photo_face, Some(face));
        // One answer short, or one too many: an error naming both counts.
        let short = onset_at(&points, &[vec![face], vec![face]]).unwrap_err();
        assert!(
            short
                .to_string()
                .contains("answered for 2 images, not the 3"),
            "{short}"
        );
        assert!(onset_at(&points, &[vec![], vec![], vec![], vec![]]).is_err());
        assert!(onset_at(&[], &[]).is_err());
    }

    #[test]
    fn every_percent_of_the_strokes() {
        let c = face_counts(2000);
        assert_eq!(c.len(), 100);
        assert_eq!(c[0], (0.01, 20));
        assert_eq!(c[99], (1.0, 2000));
        assert_eq!(face_counts(50)[0].1, 1);
    }
}
