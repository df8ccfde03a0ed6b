//! Pen-down waypoints of the exported programs ([`pen_down_waypoints`]), chosen so that the
//! controller's `movel`s stay on the verified path ([`crate::motion`] checks it): Douglas–
//! Peucker on the pen tip's path with a bound on the whole body — a sample is left out only
//! while every measured point of the body ([`BodyPoints`]) lies within [`PEN_DOWN_BOUND_MM`]
//! of its place at the controller's state on the `movel` that replaces it (the TCP on the
//! straight line at the sample's projection on it, the orientation turned as far, the joints
//! by the inverse kinematics nearest the sample: what [`crate::motion::reconstruct`] makes of
//! a `movel`).
//!
//! The pen tip is one of the measured points (the end of the pen's capsule), so its own
//! distance from the line bounds the body's deviation from below: a chord whose tip strays
//! already is split without the inverse kinematics.

use ld_kin::{Joints, Pose};
use nalgebra::{Translation3, Vector3};

use crate::motion::BodyPoints;
use crate::motion::ControllerKin;
use crate::motion::deviation_m;

use super::pen_up::kept_ends;

/// How far (mm) a measured body point may lie from the `movel` that replaces the pen-down
/// samples it skips (the check allows [`crate::motion::PEN_DOWN_LIMIT_MM`]: the blends of
/// [`crate::motion::blend_radius`] come on top).
pub const PEN_DOWN_BOUND_MM: f64 = 0.5;

/// The controller's state on the `movel` from TCP pose `pa` to `pb` where its TCP is nearest
/// `p` (the straight line's point at `p`'s projection, the orientation turned as far), by the
/// inverse kinematics nearest `near`; `None` where there is none.
fn on_line(
    kin: &ControllerKin<'_>,
    pa: &Pose,
    pb: &Pose,
    p: &Vector3<f64>,
    near: &Joints,
) -> Option<Joints> {
    let (a, b) = (pa.translation.vector, pb.translation.vector);
    let s = along(&a, &b, p);
    let d = b - a;
    let r = pa
        .rotation
        .try_slerp(&pb.rotation, s, 1e-12)
        .unwrap_or(pb.rotation);
    kin.ik_near(&Pose::from_parts(Translation3::from(a + d * s), r), near)
}

/// Where (0 at `a`, 1 at `b`) on the straight line `a` → `b` the projection of `p` lies,
/// clamped to the line's ends.
fn along(a: &Vector3<f64>, b: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    let d = b - a;
    let len2 = d.norm_squared();
    if len2 > 0.0 {
        ((p - a).dot(&d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// How far (m) `p` lies from the straight line `a` → `b` (at its projection, clamped to the
/// line's ends).
fn off_line_m(a: &Vector3<f64>, b: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    (p - (a + (b - a) * along(a, b, p))).norm()
}

/// Which samples of a pen-down run `q` (one phase; its first and last always) become `movel`
/// waypoints: Douglas–Peucker, a chord split at the skipped sample whose body points lie
/// furthest (beyond [`PEN_DOWN_BOUND_MM`]) from their place on the `movel` (see the module;
/// a sample the inverse kinematics cannot reach on the line counts as infinitely far); every
/// sample in `forced` kept.
pub fn pen_down_waypoints(
    kin: &ControllerKin<'_>,
    points: &BodyPoints,
    q: &[Joints],
    forced: &[usize],
) -> Vec<bool> {
    let (mut keep, mut stack) = kept_ends(q.len(), forced.iter().copied());
    let placement = kin.placement();
    let poses: Vec<Pose> = q.iter().map(|x| kin.tcp_pose(x)).collect();
    let bound_m = PEN_DOWN_BOUND_MM * 1e-3;
    let (mut own, mut there) = (Vec::new(), Vec::new());
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (&poses[a], &poses[b]);
        let (ta, tb) = (pa.translation.vector, pb.translation.vector);
        // the tip first: the sample furthest off the line, if it strays already
        let mut worst = (a + 1..b)
            .map(|k| (off_line_m(&ta, &tb, &poses[k].translation.vector), k))
            .fold((0.0, a), |w, x| if x.0 > w.0 { x } else { w });
        if worst.0 <= bound_m {
            worst = (0.0, a);
            for k in a + 1..b {
                let dev = match on_line(kin, pa, pb, &poses[k].translation.vector, &q[k]) {
                    Some(c) => {
                        points.at_into(placement, &q[k], &mut own);
                        points.at_into(placement, &c, &mut there);
                        deviation_m(&own, &there)
                    }
                    None => f64::INFINITY,
                };
                if dev > worst.0 {
                    worst = (dev, k);
                }
            }
        }
        if worst.0 > bound_m {
            keep[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::placement;
    use ld_kin::Side;

    #[test]
    fn a_straight_run_is_one_move_and_a_corner_is_kept() {
        let pl = placement();
        let kin = ControllerKin::with_pen(pl, Side::Right);
        let points = BodyPoints::new(pl, Side::Right);
        let q0 = pl.arm(Side::Right).home;
        let p0 = kin.tcp_pose(&q0);
        // 20 mm straight in 1 mm samples, then 10 mm at a right angle
        let mut poses: Vec<Pose> = (0..=20)
            .map(|k| Translation3::new(f64::from(k) * 1e-3, 0.0, 0.0) * p0)
            .collect();
        poses.extend((1..=10).map(|k| Translation3::new(0.02, f64::from(k) * 1e-3, 0.0) * p0));
        let mut near = q0;
        let q: Vec<Joints> = poses
            .iter()
            .map(|p| {
                near = kin
                    .ik_near(p, &near)
                    .unwrap_or_else(|| panic!("no IK at {p:?}"));
                near
            })
            .collect();
        let keep = pen_down_waypoints(&kin, &points, &q, &[]);
        let kept: Vec<usize> = (0..q.len()).filter(|&k| keep[k]).collect();
        assert_eq!(kept, vec![0, 20, 30]);
        // a forced sample stays
        let keep = pen_down_waypoints(&kin, &points, &q, &[7]);
        assert!(keep[7]);
    }
}
