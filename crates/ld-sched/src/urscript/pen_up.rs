//! Pen-up waypoints and blends of the exported programs, chosen so that the controller's path
//! stays on the verified one ([`crate::motion`] checks it):
//!
//! - [`pen_up_waypoints`]: Douglas–Peucker in joint space with a Cartesian bound on every
//!   link — a sample is left out only while every measured point of the body
//!   ([`BodyPoints`]: the end points of every capsule, the corners of every box) lies within
//!   [`PEN_UP_BOUND_MM`] of its place at the chord the controller's `movej` follows (the
//!   sample's projection on it in joint space) — and the corners where the path's pieces
//!   meet always kept ([`piece_corners`]);
//! - [`fit_blends`]: each blend radius at most [`crate::motion::BLEND_SHARE`] of the shorter
//!   neighbouring move ([`crate::motion::blend_radius`]: blends never overlap), none at a
//!   corner, at a change between `movej` and `movel` or at a stop, and a `movej` blend
//!   halved until its middle lies within [`BLEND_BOUND_MM`] of the waypoint for the whole
//!   body ([`joint_blend_radius`]).
//!
//! How the planner joins a move's pieces: a pen-up move is a Cartesian line, a joint move
//! (linear in joint space), or a join of them (`moves.rs`: the samples of one piece follow the
//! last of the one before), all of phase `Travel`. A joint piece's samples lie exactly on one
//! line in joint space and a Cartesian line's do not, so the corners are the ends of the runs
//! of collinear joint steps.

use ld_kin::{JOINTS, Joints};

use crate::motion::BodyPoints;
use crate::motion::ControllerKin;
use crate::motion::blend_radius;
use crate::motion::deviation_m;
use crate::motion::joint_blend_radius;

use super::straight::Stmt;

/// How far (mm) a measured body point may lie from the `movej` chord that replaces the
/// pen-up samples it skips.
pub const PEN_UP_BOUND_MM: f64 = 0.5;

/// The blend radius a pen-up `movej` waypoint asks for (m).
pub const JOINT_BLEND_M: f64 = 0.002;

/// How far (mm) the middle of a `movej` blend may lie from its waypoint for the whole body.
pub const BLEND_BOUND_MM: f64 = 0.3;

/// Two joint steps in a row whose directions agree this closely (cosine) belong to one joint
/// piece.
const COLLINEAR_COS: f64 = 1.0 - 1e-9;

fn sub(a: &Joints, b: &Joints) -> Joints {
    std::array::from_fn(|j| a[j] - b[j])
}

fn dot(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS).map(|j| a[j] * b[j]).sum()
}

/// The samples (indices into `q`) where a joint piece (a run of at least two collinear joint
/// steps) meets another piece: the first and last sample of every such run, the path's own
/// ends left out.
pub fn piece_corners(q: &[Joints]) -> Vec<usize> {
    let n = q.len();
    if n < 3 {
        return Vec::new();
    }
    let collinear = |k: usize| {
        // steps k-1 → k and k → k+1
        let (a, b) = (sub(&q[k], &q[k - 1]), sub(&q[k + 1], &q[k]));
        let (na, nb) = (dot(&a, &a).sqrt(), dot(&b, &b).sqrt());
        na > 0.0 && nb > 0.0 && dot(&a, &b) >= COLLINEAR_COS * na * nb
    };
    // inner[k]: sample k lies inside a joint piece
    let inner: Vec<bool> = (0..n).map(|k| k > 0 && k + 1 < n && collinear(k)).collect();
    let mut out = Vec::new();
    for k in 1..n - 1 {
        let starts = !inner[k] && inner.get(k + 1).copied().unwrap_or(false);
        let ends = !inner[k] && inner[k - 1];
        if starts || ends {
            out.push(k);
        }
    }
    out
}

/// The samples of a run of `n` kept before Douglas–Peucker starts (its first and last, and
/// `forced`), and the spans between them for it to split.
pub(super) fn kept_ends(
    n: usize,
    forced: impl IntoIterator<Item = usize>,
) -> (Vec<bool>, Vec<(usize, usize)>) {
    let mut keep = vec![false; n];
    if n == 0 {
        return (keep, Vec::new());
    }
    keep[0] = true;
    keep[n - 1] = true;
    for k in forced {
        if let Some(x) = keep.get_mut(k) {
            *x = true;
        }
    }
    let mut spans = Vec::new();
    let mut a = 0;
    for (b, _) in keep.iter().enumerate().skip(1).filter(|x| *x.1) {
        spans.push((a, b));
        a = b;
    }
    (keep, spans)
}

/// Which samples of a pen-up run `q` (its first and last always) become `movej` waypoints:
/// Douglas–Peucker in joint space, a chord split while the body points of some skipped sample
/// lie more than [`PEN_UP_BOUND_MM`] from their place at its projection on the chord (at the
/// worst such sample, or for a chord that strays at a few of its samples already, the worst of
/// those); every sample in `forced` (and every piece corner) kept. The exact deviation
/// (forward kinematics) is measured only where [`BodyPoints::move_bound_m`] allows more than
/// the bound.
pub fn pen_up_waypoints(
    kin: &ControllerKin<'_>,
    points: &BodyPoints,
    q: &[Joints],
    forced: &[usize],
) -> Vec<bool> {
    let n = q.len();
    let corners = piece_corners(q);
    let (mut keep, mut stack) = kept_ends(n, forced.iter().chain(&corners).copied());
    let placement = kin.placement();
    // the samples' own body points, placed when first needed
    let mut own: Vec<Option<Vec<nalgebra::Vector3<f64>>>> = vec![None; n];
    let bound_m = PEN_UP_BOUND_MM * 1e-3;
    let mut at = Vec::new();
    let mut exact = |k: usize, c: &Joints, at: &mut Vec<nalgebra::Vector3<f64>>| -> f64 {
        points.at_into(placement, c, at);
        let p = own[k].get_or_insert_with(|| points.at(placement, &q[k]));
        deviation_m(p, at)
    };
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let d = sub(&q[b], &q[a]);
        let len2 = dot(&d, &d);
        // each skipped sample's place on the chord and a cheap bound of its deviation
        let mut cand: Vec<(f64, usize, Joints)> = (a + 1..b)
            .map(|k| {
                let s = if len2 > 0.0 {
                    (dot(&sub(&q[k], &q[a]), &d) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let c: Joints = std::array::from_fn(|j| q[a][j] + d[j] * s);
                (points.move_bound_m(&q[k], &c), k, c)
            })
            .filter(|x| x.0 > bound_m)
            .collect();
        // a chord far too long shows it in a few of its samples: look at every eighth first
        // and split at the worst of them if it strays
        let mut worst = (0.0, a);
        for (_, k, c) in cand.iter().step_by(8) {
            let dev = exact(*k, c, &mut at);
            if dev > worst.0 {
                worst = (dev, *k);
            }
        }
        if worst.0 <= bound_m {
            // else the exact deviation wherever the bound could still be the largest (the
            // samples in falling order of their bound): the true worst sample
            cand.sort_by(|x, y| y.0.total_cmp(&x.0));
            for (upper, k, c) in &cand {
                if *upper <= worst.0 {
                    break;
                }
                let dev = exact(*k, c, &mut at);
                if dev > worst.0 {
                    worst = (dev, *k);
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

/// The blends of a motion's statements (`from`: the joints it starts at): each move's radius
/// (asked for in the statement) fitted as the module says.
pub fn fit_blends(kin: &ControllerKin<'_>, points: &BodyPoints, from: Joints, stmts: &mut [Stmt]) {
    let placement = kin.placement();
    let target = |s: &Stmt| match s {
        Stmt::Linear { q, .. } | Stmt::Joint { q, .. } => Some(*q),
        Stmt::Sync(_) => None,
    };
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let mut deviation = |x: &Joints, y: &Joints| {
        points.at_into(placement, x, &mut a);
        points.at_into(placement, y, &mut b);
        deviation_m(&a, &b)
    };
    let mut prev = from;
    for k in 0..stmts.len() {
        let next = stmts.get(k + 1).and_then(|s| match s {
            // a blend only into a move of the same kind
            Stmt::Joint { q, .. } if matches!(stmts[k], Stmt::Joint { .. }) => Some(*q),
            Stmt::Linear { q, .. } if matches!(stmts[k], Stmt::Linear { .. }) => Some(*q),
            _ => None,
        });
        let Some(here) = target(&stmts[k]) else {
            continue;
        };
        match (&mut stmts[k], next) {
            (Stmt::Joint { r, .. }, Some(nq)) if *r > 0.0 => {
                *r = joint_blend_radius(
                    kin,
                    &prev,
                    &here,
                    &nq,
                    *r,
                    BLEND_BOUND_MM * 1e-3,
                    &mut deviation,
                );
            }
            (Stmt::Linear { r, .. }, Some(nq)) if *r > 0.0 => {
                let p = |q: &Joints| kin.tcp_pose(q).translation.vector;
                let (pp, ph, pn) = (p(&prev), p(&here), p(&nq));
                *r = blend_radius(*r, (ph - pp).norm(), (pn - ph).norm());
            }
            (Stmt::Joint { r, .. } | Stmt::Linear { r, .. }, _) => *r = 0.0,
            (Stmt::Sync(_), _) => {}
        }
        prev = here;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_are_where_a_joint_piece_meets_a_line() {
        // a curve (a Cartesian line in joint space), then a joint piece, then a curve
        let mut q: Vec<Joints> = (0..6)
            .map(|k| {
                let t = f64::from(k) * 0.01;
                [t, t * t * 10.0, 0.0, 0.0, 0.0, 0.0]
            })
            .collect();
        let last = q[5];
        for k in 1..=5 {
            let t = f64::from(k) * 0.02;
            q.push([last[0] - t, last[1], t, 0.0, 0.0, 0.0]);
        }
        let joint_end = q[10];
        for k in 1..=4 {
            let t = f64::from(k) * 0.01;
            q.push([
                joint_end[0],
                joint_end[1] + t,
                joint_end[2] + t * t * 20.0,
                0.0,
                0.0,
                0.0,
            ]);
        }
        assert_eq!(piece_corners(&q), vec![5, 10]);
        // one joint piece alone has none; a curve alone has none
        let line: Vec<Joints> = (0..8)
            .map(|k| [f64::from(k) * 0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
            .collect();
        assert!(piece_corners(&line).is_empty());
        assert!(piece_corners(&q[..6]).is_empty());
    }
}
