//! The handshake between the two arms' controllers, so that a real run keeps the verified
//! order however fast or slow each arm really is.
//!
//! Each arm's timeline is tiled by its zone windows ([`crate::zones`]: a quarter second or a
//! small joint change of a motion, or a whole wait). The scheduler reserved every window
//! against every window of the other arm it overlaps in planned time. On the real cell each
//! arm counts the windows it has finished and, before it starts window `w` (planned to start
//! at `T`), waits until the other arm has finished every window planned to end by `T`. Then
//! two windows can only be under way at the same time if they overlap in planned time —
//! pairs whose zones the scheduler kept apart — whatever the real speeds: if window `a` of
//! one arm ends (planned) before window `b` of the other starts, `b` waits for `a`. Nor can
//! the arms wait for each other in a circle: the window an arm waits for ends (planned) no
//! later than the start of the window it holds back, and the other arm's wait, if any, is
//! for windows that end earlier still, all of them already done.
//!
//! A sync point is emitted where the need grows, and where the arm's count reaches a value
//! the other arm waits for; [`crate::urscript`] turns them into calls to `ld_sync(done,
//! need)`, which a small coordinator (`python -m ldcore.sync`) answers over TCP.

use ld_kin::PerArm;

use crate::timeline::{ArmTimeline, Timeline};

/// One window of an arm's timeline, in planned run time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// The segment it belongs to.
    pub segment: usize,
    /// Which of the segment's zones.
    pub zone: usize,
    /// Planned start (s).
    pub t0_s: f64,
    /// Planned end (s).
    pub t1_s: f64,
}

/// Before window `window` (= the number of windows the arm has finished): report that count,
/// and wait until the other arm has finished `need` windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncPoint {
    /// The window about to start, which is also the arm's count of finished windows.
    pub window: usize,
    /// Its segment.
    pub segment: usize,
    /// Its zone in the segment.
    pub zone: usize,
    /// Windows of the other arm that must be finished first.
    pub need: usize,
    /// The other arm waits for this count: the arm must have stopped (no blend) and report
    /// it before going on.
    pub report: bool,
}

/// Tolerance on planned times (s).
const EPS_S: f64 = 1e-9;

/// An arm's windows in timeline order (they tile its timeline).
pub fn windows(arm: &ArmTimeline) -> Vec<Window> {
    let mut out = Vec::new();
    for (i, seg) in arm.segments.iter().enumerate() {
        if seg.zones.is_empty() {
            out.push(Window {
                segment: i,
                zone: 0,
                t0_s: seg.t0_s,
                t1_s: seg.t1_s(),
            });
        }
        for (k, z) in seg.zones.iter().enumerate() {
            out.push(Window {
                segment: i,
                zone: k,
                t0_s: seg.t0_s + z.t0_s,
                t1_s: seg.t0_s + z.t1_s.min(seg.duration_s),
            });
        }
    }
    out
}

/// For every window of `mine`, how many windows of `theirs` must be finished before it starts.
pub fn needs(mine: &[Window], theirs: &[Window]) -> Vec<usize> {
    // windows tile the timeline in order, so their ends are sorted
    mine.iter()
        .map(|w| theirs.partition_point(|o| o.t1_s <= w.t0_s + EPS_S))
        .collect()
}

/// The sync points of both arms.
pub fn sync_points(timeline: &Timeline) -> PerArm<Vec<SyncPoint>> {
    let w = PerArm::from_fn(|side| windows(timeline.arm(side)));
    let need = PerArm::from_fn(|side| needs(&w[side], &w[side.other()]));
    PerArm::from_fn(|side| {
        let mine = &w[side];
        let mut out = Vec::new();
        // counts of this arm that the other arm waits for
        let mut awaited = vec![false; mine.len() + 1];
        for &n in &need[side.other()] {
            if let Some(x) = awaited.get_mut(n) {
                *x = true;
            }
        }
        // nothing to report before the first window
        awaited[0] = false;
        let mut last_need = 0;
        for (i, win) in mine.iter().enumerate() {
            let n = need[side][i];
            if n > last_need || awaited[i] {
                out.push(SyncPoint {
                    window: i,
                    segment: win.segment,
                    zone: win.zone,
                    need: n,
                    report: awaited[i],
                });
                last_need = last_need.max(n);
            }
        }
        if awaited[mine.len()] {
            // the other arm waits for this arm to finish everything
            out.push(SyncPoint {
                window: mine.len(),
                segment: timeline.arm(side).segments.len(),
                zone: 0,
                need: last_need,
                report: true,
            });
        }
        out
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ld_kin::Side;

    use crate::timeline::{Activity, Segment};

    fn seg(t0: f64, d: f64) -> Segment {
        Segment {
            t0_s: t0,
            duration_s: d,
            activity: Activity::Wait,
            path: None,
            q_start: [0.0; ld_kin::JOINTS],
            shared: false,
            zones: Vec::new(),
        }
    }

    fn arm(side: Side, cuts: &[(f64, f64)]) -> ArmTimeline {
        let mut a = ArmTimeline::new(side, [0.0; ld_kin::JOINTS]);
        for &(t0, d) in cuts {
            a.segments.push(seg(t0, d));
        }
        a
    }

    #[test]
    fn each_window_waits_for_what_ends_before_it() {
        // left: [0,1] [1,3] [3,4]; right: [0,2] [2,2.5] [2.5,5]
        let t = Timeline {
            arms: PerArm::new(
                arm(Side::Left, &[(0.0, 1.0), (1.0, 2.0), (3.0, 1.0)]),
                arm(Side::Right, &[(0.0, 2.0), (2.0, 0.5), (2.5, 2.5)]),
            ),
        };
        let wl = windows(&t.arms.left);
        let wr = windows(&t.arms.right);
        assert_eq!(needs(&wl, &wr), vec![0, 0, 2]);
        assert_eq!(needs(&wr, &wl), vec![0, 1, 1]);
        let PerArm { left: l, right: r } = sync_points(&t);
        // left: window 1 is awaited by the right (need 1), window 2 needs 2
        assert_eq!(
            l.iter().map(|p| (p.window, p.need)).collect::<Vec<_>>(),
            vec![(1, 0), (2, 2)]
        );
        // right: window 1 needs 1; windows 2 is awaited by the left
        assert_eq!(
            r.iter().map(|p| (p.window, p.need)).collect::<Vec<_>>(),
            vec![(1, 1), (2, 1)]
        );
        // which of them the other arm waits for
        assert_eq!(
            l.iter().map(|p| p.report).collect::<Vec<_>>(),
            vec![true, false]
        );
        assert_eq!(
            r.iter().map(|p| p.report).collect::<Vec<_>>(),
            vec![false, true]
        );
    }
}
