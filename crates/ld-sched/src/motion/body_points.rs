//! The points of an arm's body that the motion model measures deviations at
//! ([`BodyPoints`]): the end points of every capsule of the collision model
//! ([`crate::body`]: the links, the tool's capsules, the pen) and the corners of every box of
//! the tool, in their link frames, placed by forward kinematics.
//!
//! Every point of a capsule's axis is a convex combination of its two end points, and every
//! point of a box one of its corners, in the link's frame; a rigid motion keeps the weights,
//! so a point of a shape moves between two joint states by at most the largest move of those
//! points (the triangle inequality). So when every one of these points of one state lies
//! within `d` of its place in another, every point of every shape does: [`deviation_m`]
//! bounds how far the body's shapes are apart, and the verification's distances change by at
//! most that much.

use ld_kin::{JOINTS, Joints, Placement, Pose, Side};
use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::body::ArmBody;

/// The measured points of one arm, each in the DH frame of the link it moves with (DH frame
/// k moves with the link below the k-th joint), so that forward kinematics is the DH chain.
#[derive(Debug, Clone)]
pub struct BodyPoints {
    side: Side,
    /// (DH frame, point in it).
    points: Vec<(usize, Vector3<f64>)>,
    /// Per joint, a bound on how far any point moves per radian of that joint
    /// ([`BodyPoints::move_bound_m`]).
    reach_m: Joints,
}

impl BodyPoints {
    /// The points of `side`'s arm in `placement`.
    pub fn new(placement: &Placement, side: Side) -> Self {
        let body = ArmBody::new(placement, side);
        let arm = placement.arm(side);
        let model = &arm.model;
        // the DH frame each link moves with: how many actuated joints lie between it and the
        // root
        let mut frame_of = vec![0usize; model.links().len()];
        for cj in model.chain() {
            let up = frame_of.get(cj.parent_link).copied().unwrap_or(0);
            if let Some(f) = frame_of.get_mut(cj.child_link) {
                *f = up + usize::from(cj.actuated.is_some());
            }
        }
        // each point in its DH frame, from one state (the home state: any will do, the links
        // are rigid)
        let q = arm.home;
        let links = model.link_poses(&q);
        let g = model.geometry();
        let frames = g.dh.frames(&q);
        let dh_from_root = |f: usize| -> Pose {
            let (r, t) = frames.get(f).copied().unwrap_or(frames[0]);
            let m = Matrix3::from_row_slice(&r);
            let dh0_from_dhf = Pose::from_parts(
                Translation3::new(t[0], t[1], t[2]),
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
            );
            (g.root_from_dh0 * dh0_from_dhf).inverse()
        };
        let mut points = Vec::new();
        let mut add = |link: usize, p: Vector3<f64>| {
            let f = frame_of.get(link).copied().unwrap_or(0).min(JOINTS);
            let root_from_link = links.get(link).copied().unwrap_or_else(Pose::identity);
            points.push((
                f,
                (dh_from_root(f) * root_from_link * Point3::from(p)).coords,
            ));
        };
        for p in &body.parts {
            add(p.link, p.a_link);
            if (p.b_link - p.a_link).norm() > 1e-12 {
                add(p.link, p.b_link);
            }
        }
        for b in &body.boxes {
            for corner in 0..8 {
                let s = Vector3::new(
                    if corner & 1 == 0 { -1.0 } else { 1.0 },
                    if corner & 2 == 0 { -1.0 } else { 1.0 },
                    if corner & 4 == 0 { -1.0 } else { 1.0 },
                );
                add(b.link, b.centre_link + b.half_m.component_mul(&s));
            }
        }
        // joint j turns about the z axis of DH frame j - 1: a point of frame f ≥ j lies at
        // most the frames' offsets from j - 1 to f plus its own offset from frame f's origin
        // from any point of that axis, whatever the joints between
        let d = [g.dh.d1, 0.0, 0.0, g.dh.d4, g.dh.d5, g.dh.d6];
        let a = [0.0, g.dh.a2, g.dh.a3, 0.0, 0.0, 0.0];
        let offset: Vec<f64> = (0..JOINTS).map(|k| a[k].hypot(d[k])).collect();
        let mut reach_m = [0.0; JOINTS];
        for (j, r) in reach_m.iter_mut().enumerate() {
            for (f, p) in &points {
                if *f > j {
                    let along: f64 = offset[j..*f].iter().sum();
                    *r = f64::max(*r, along + p.norm());
                }
            }
        }
        Self {
            side,
            points,
            reach_m,
        }
    }

    /// A bound (m) on how far any point moves between joint states `a` and `b`:
    /// Σⱼ reachⱼ·|aⱼ − bⱼ|, reachⱼ the largest distance of a point moved by joint j from its
    /// axis (the points move joint by joint along arcs about each axis in turn).
    pub fn move_bound_m(&self, a: &Joints, b: &Joints) -> f64 {
        (0..JOINTS)
            .map(|j| self.reach_m[j] * (a[j] - b[j]).abs())
            .sum()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// `true` for a body without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The points (in the arm's DH frame 0, m: a rigid transform of the world frame, which
    /// deviations between two states do not see) at joint state `q`, written into `out`.
    pub fn at_into(&self, placement: &Placement, q: &Joints, out: &mut Vec<Vector3<f64>>) {
        // plain arithmetic (the hot loop of the pen-up waypoints and the check)
        let m = placement.arm(self.side).model.geometry().dh.frames(q);
        out.clear();
        for (f, p) in &self.points {
            let (r, t) = &m[*f];
            let (x, y, z) = (p.x, p.y, p.z);
            out.push(Vector3::new(
                r[0] * x + r[1] * y + r[2] * z + t[0],
                r[3] * x + r[4] * y + r[5] * z + t[1],
                r[6] * x + r[7] * y + r[8] * z + t[2],
            ));
        }
    }

    /// The points at `q`.
    pub fn at(&self, placement: &Placement, q: &Joints) -> Vec<Vector3<f64>> {
        let mut out = Vec::with_capacity(self.points.len());
        self.at_into(placement, q, &mut out);
        out
    }
}

/// The largest distance (m) between corresponding points of `a` and `b` (two states of one
/// body, [`BodyPoints`]): a bound on how far any point of its shapes moved.
pub fn deviation_m(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        let (dx, dy, dz) = (x.x - y.x, x.y - y.y, x.z - y.z);
        worst = worst.max(dx * dx + dy * dy + dz * dz);
    }
    worst.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::placement;

    #[test]
    fn the_plain_dh_frames_are_the_dh_chain() {
        let dh = placement().arm(Side::Left).model.geometry().dh;
        let q = [0.3, -1.1, 1.7, -2.2, -1.4, 0.9];
        let (r, t) = dh.fk_matrix(&q);
        let f = dh.frames(&q)[JOINTS];
        for row in 0..3 {
            assert!((f.1[row] - t[row]).abs() < 1e-12);
            for col in 0..3 {
                assert!((f.0[3 * row + col] - r[(row, col)]).abs() < 1e-12);
            }
        }
        let o = dh.frame_origins(&q);
        for (k, frame) in dh.frames(&q).iter().enumerate() {
            assert!((Vector3::from(frame.1) - o[k]).norm() < 1e-12, "frame {k}");
        }
    }

    #[test]
    fn the_points_bound_every_point_of_the_shapes() {
        let p = placement();
        for side in Side::BOTH {
            let pts = BodyPoints::new(p, side);
            let mut body = ArmBody::new(p, side);
            assert!(pts.len() >= 2 * body.parts.len(), "{side}: {}", pts.len());
            let home = p.arm(side).home;
            let mut moved = home;
            for (j, d) in [0.01, -0.02, 0.015, 0.03, -0.01, 0.02].iter().enumerate() {
                moved[j] += d;
            }
            let d = deviation_m(&pts.at(p, &home), &pts.at(p, &moved));
            // points along every capsule's axis and inside every box move no further
            let (mut caps0, mut caps1) = (Vec::new(), Vec::new());
            let (mut boxes0, mut boxes1) = (Vec::new(), Vec::new());
            body.shapes_into(p, &home, &mut caps0, &mut boxes0);
            body.shapes_into(p, &moved, &mut caps1, &mut boxes1);
            let mut worst: f64 = 0.0;
            for (c0, c1) in caps0.iter().zip(&caps1) {
                for k in 0..=10 {
                    let t = f64::from(k) / 10.0;
                    let a = c0.a + (c0.b - c0.a) * t;
                    let b = c1.a + (c1.b - c1.a) * t;
                    worst = worst.max((a - b).norm());
                }
            }
            for (b0, b1) in boxes0.iter().zip(&boxes1) {
                for s in [
                    Vector3::new(0.3, -0.7, 0.1),
                    Vector3::new(-1.0, 1.0, 1.0),
                    Vector3::zeros(),
                ] {
                    let a = b0.centre + b0.rotation * b0.half_m.component_mul(&s);
                    let b = b1.centre + b1.rotation * b1.half_m.component_mul(&s);
                    worst = worst.max((a - b).norm());
                }
            }
            assert!(worst > 1e-3, "{side}: the move is not small: {worst}");
            // the points are the capsules' end points, in DH frame 0
            let arm = p.arm(side);
            let world_from_dh0 = arm.world_from_base * arm.model.geometry().root_from_dh0;
            let at = pts.at(p, &moved);
            for (k, c) in caps1.iter().enumerate() {
                let near = |x: &Vector3<f64>| {
                    at.iter()
                        .map(|y| ((world_from_dh0 * Point3::from(*y)).coords - x).norm())
                        .fold(f64::INFINITY, f64::min)
                };
                assert!(
                    near(&c.a) < 1e-9 && near(&c.b) < 1e-9,
                    "{side}: capsule {k}"
                );
            }
            assert!(worst <= d + 1e-12, "{side}: {worst} > {d}");
            assert!(d <= pts.move_bound_m(&home, &moved), "{side}: the bound");
        }
    }
}
