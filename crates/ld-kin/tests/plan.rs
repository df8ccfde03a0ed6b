//! End-to-end: a synthetic plan drawn by both arms of the default cell, timed; and the
//! messages a user sees for bad input.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use ld_kin::synthetic::{self, CANVAS_PX};
use ld_kin::{Cell, KinError, Placement, Side, path::Phase};

#[test]
fn both_arms_draw_a_synthetic_plan_within_limits() {
    let placement = Placement::default_cell().unwrap();
    let strokes = synthetic::strokes(300, 11);
    for side in Side::BOTH {
        let refs = synthetic::on_side(&placement, &strokes, side);
        assert!(refs.len() > 100, "{side}: {}", refs.len());
        let arm = placement.arm(side);
        let paths = placement
            .plan_strokes(side, &refs, [CANVAS_PX, CANVAS_PX], &arm.home)
            .unwrap();
        let lim = placement.timing_limits(side);
        let max_step = placement.cell().motion.max_joint_step_rad;
        let mut q = arm.home;
        let mut drawn = 0;
        for p in &paths {
            // continuity between paths, no jumps, inside limits, pen normal while drawing
            let first = p.first_q().unwrap();
            assert!(
                (0..ld_kin::JOINTS).all(|j| (first[j] - q[j]).abs() < 1e-9),
                "{:?}",
                p.motion
            );
            assert!(p.max_step_rad() <= max_step);
            for s in &p.samples {
                assert!(arm.model.limits().contains(&s.q, 0.0));
                if s.phase == Phase::Draw {
                    let tip = arm.world_from_tip(&s.q);
                    assert!(tip.translation.vector.z.abs() < 1e-9);
                    let z = tip.rotation * nalgebra::Vector3::z();
                    // the cell's tilt, off the paper normal
                    let tilt = placement.cell().pen.tilt_deg.to_radians();
                    assert!((z.z + tilt.cos()).abs() < 1e-9, "{z:?}");
                    drawn += 1;
                }
            }
            let t = placement.time_path(p).unwrap();
            let u = t.limit_use(&lim);
            assert!(
                u.velocity <= 1.0 + 1e-9 && u.accel <= 1.0 + 1e-9 && u.tip_speed <= 1.0 + 1e-9,
                "{:?}: {u:?}",
                p.motion
            );
            q = *p.last_q().unwrap();
        }
        assert!(drawn > 1000);
    }
}

#[test]
fn bad_input_messages_are_clear() {
    // cell with a typo'd key: names the key and the line
    let e = Cell::from_toml_str("[pen]\nlenght_mm = 100\n").unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("lenght_mm") && msg.contains("line 2"), "{msg}");
    // canvas out of reach: names arm, corner, amount
    let mut cell = Cell::default();
    cell.canvas.origin_m = [-0.08, 0.7, 0.0];
    let e = Placement::new(&cell).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("corner") && msg.contains("mm") && msg.contains("arm"),
        "{msg}"
    );
    assert!(matches!(e, KinError::CanvasOutOfReach { .. }));
    // malformed URDF
    let e = ld_kin::RobotModel::from_urdf_str("<robot", "").unwrap_err();
    assert!(e.to_string().starts_with("URDF"), "{e}");
}
