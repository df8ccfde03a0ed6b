//! The collision bodies of one arm: the capsules fitted to UR's collision meshes, per link
//! (`ld_kin::shapes`, in the URDF link frames; every mesh vertex lies inside them), the
//! tool's shapes from `[tool]` (pen holder or gripper: capsules and boxes in the tool0 frame,
//! `ld_kin::tool`), and one capsule for the pen (tool flange to pen tip, the cell's pen
//! radius), placed in the world by forward kinematics; and [`ArmsDistance`], the closest
//! distance between the two arms' shapes at given joint states.

use ld_kin::{ArmPlacement, Joints, PerArm, Placement, Pose, Side, ToolShape};
use nalgebra::{Point3, Vector3};

use crate::capsules::{Capsule, Cuboid};

/// One box of the arm's model (the tool's), in its link frame, edges along the frame's axes.
#[derive(Debug, Clone)]
pub struct BoxPart {
    /// Name, e.g. `left_tool/robotiq-3f gripper palm`.
    pub name: String,
    /// Index of the link in `model.links()` (tool0's).
    pub link: usize,
    /// Centre in the link frame (m).
    pub centre_link: Vector3<f64>,
    /// Half the size along the link frame's axes (m).
    pub half_m: Vector3<f64>,
}

/// One capsule of the arm's model, in its link frame.
#[derive(Debug, Clone)]
pub struct BodyPart {
    /// Name, e.g. `left_forearm_link` or `left_pen`.
    pub name: String,
    /// Index of the link in `model.links()` (the pen: tool0's index).
    pub link: usize,
    /// Axis segment end points in the link frame (m).
    pub a_link: Vector3<f64>,
    /// Axis segment end points in the link frame (m).
    pub b_link: Vector3<f64>,
    /// Radius (m).
    pub radius_m: f64,
    /// Mounted on the table (the base and the shoulder): left out of the table check.
    pub mounted: bool,
    /// The pen: left out of the table and canvas checks (its tip touches the paper).
    pub pen: bool,
}

/// The capsule model of one arm.
#[derive(Debug, Clone)]
pub struct ArmBody {
    /// Which arm.
    pub side: Side,
    /// Its capsules.
    pub parts: Vec<BodyPart>,
    /// Its boxes (the tool's).
    pub boxes: Vec<BoxPart>,
    world_from_base: Pose,
    scratch: Vec<Pose>,
}

impl ArmBody {
    /// The model of `side`'s arm in `placement`.
    pub fn new(placement: &Placement, side: Side) -> Self {
        let arm: &ArmPlacement = placement.arm(side);
        let links = arm.model.links();
        let mut parts = Vec::new();
        for (i, link) in links.iter().enumerate() {
            let base_name = link.name.trim_start_matches(side.prefix());
            let Some(shapes) = arm.shapes.link(base_name) else {
                continue;
            };
            for (k, shape) in shapes.capsules.iter().enumerate() {
                let name = if shapes.capsules.len() > 1 {
                    format!("{}/{k}", link.name)
                } else {
                    link.name.clone()
                };
                parts.push(BodyPart {
                    name,
                    link: i,
                    a_link: shape.a_m,
                    b_link: shape.b_m,
                    radius_m: shape.radius_m,
                    mounted: base_name == "base_link" || base_name == "shoulder_link",
                    pen: false,
                });
            }
        }
        // the tool: its capsules and boxes on tool0
        let tool0 = links.len().saturating_sub(1);
        let mut boxes = Vec::new();
        for t in placement.tool_shapes() {
            let name = format!("{}tool/{}", side.prefix(), t.label);
            match &t.shape {
                ToolShape::Capsule { a_m, b_m, radius_m } => parts.push(BodyPart {
                    name,
                    link: tool0,
                    a_link: *a_m,
                    b_link: *b_m,
                    radius_m: *radius_m,
                    mounted: false,
                    pen: false,
                }),
                ToolShape::Cuboid { centre_m, half_m } => boxes.push(BoxPart {
                    name,
                    link: tool0,
                    centre_link: *centre_m,
                    half_m: *half_m,
                }),
            }
        }
        // the pen: from the flange to the tip along tool0's z axis
        let tip = arm.tool0_from_tip.translation.vector;
        parts.push(BodyPart {
            name: format!("{}pen", side.prefix()),
            link: tool0,
            a_link: Vector3::zeros(),
            b_link: tip,
            radius_m: placement.cell().pen.radius_mm * 1e-3,
            mounted: false,
            pen: true,
        });
        Self {
            side,
            parts,
            boxes,
            world_from_base: arm.world_from_base,
            scratch: Vec::with_capacity(links.len()),
        }
    }

    /// The capsules (world frame) at joint state `q`, in the order of `parts`, written into
    /// `out`.
    pub fn capsules_into(&mut self, placement: &Placement, q: &Joints, out: &mut Vec<Capsule>) {
        let model = &placement.arm(self.side).model;
        model.link_poses_into(q, &mut self.scratch);
        out.clear();
        for p in &self.parts {
            let pose = self.world_from_base * self.scratch[p.link];
            out.push(Capsule {
                a: (pose * Point3::from(p.a_link)).coords,
                b: (pose * Point3::from(p.b_link)).coords,
                radius_m: p.radius_m,
            });
        }
    }

    /// The capsules and the boxes (world frame) at joint state `q`, in the order of `parts`
    /// and `boxes`, written into `caps` and `boxes`.
    pub fn shapes_into(
        &mut self,
        placement: &Placement,
        q: &Joints,
        caps: &mut Vec<Capsule>,
        boxes: &mut Vec<Cuboid>,
    ) {
        self.capsules_into(placement, q, caps);
        boxes.clear();
        for b in &self.boxes {
            let Some(link) = self.scratch.get(b.link) else {
                continue;
            };
            let pose = self.world_from_base * link;
            boxes.push(Cuboid {
                centre: (pose * Point3::from(b.centre_link)).coords,
                rotation: pose.rotation,
                half_m: b.half_m,
            });
        }
    }

    /// The capsules (world frame) at joint state `q`.
    pub fn capsules(&mut self, placement: &Placement, q: &Joints) -> Vec<Capsule> {
        let mut out = Vec::with_capacity(self.parts.len());
        self.capsules_into(placement, q, &mut out);
        out
    }
}

/// The closest distance between the two arms' shapes at given joint states: every pair the
/// verification's arm–arm check measures (capsule–capsule in closed form, each arm's tool
/// boxes against the other arm's capsules and boxes), none skipped.
#[derive(Debug, Clone)]
pub struct ArmsDistance {
    bodies: PerArm<ArmBody>,
    caps: PerArm<Vec<Capsule>>,
    boxes: PerArm<Vec<Cuboid>>,
}

impl ArmsDistance {
    /// Both arms' models in `placement`.
    pub fn new(placement: &Placement) -> Self {
        Self {
            bodies: PerArm::from_fn(|side| ArmBody::new(placement, side)),
            caps: PerArm::default(),
            boxes: PerArm::default(),
        }
    }

    /// The closest surface distance (m; negative = the depth of the deepest overlap) between
    /// the left arm at `left_q` and the right arm at `right_q`.
    pub fn distance_m(&mut self, placement: &Placement, left_q: &Joints, right_q: &Joints) -> f64 {
        for (side, q) in [(Side::Left, left_q), (Side::Right, right_q)] {
            self.bodies[side].shapes_into(
                placement,
                q,
                &mut self.caps[side],
                &mut self.boxes[side],
            );
        }
        let (lc, rc) = (&self.caps.left, &self.caps.right);
        let (lb, rb) = (&self.boxes.left, &self.boxes.right);
        let caps = lc.iter().flat_map(|a| rc.iter().map(|b| a.distance(b)));
        let left_boxes = lb.iter().flat_map(|a| {
            rc.iter()
                .map(|c| a.distance_to_capsule(c).distance_m)
                .chain(rb.iter().map(|b| a.distance_to_box(b).distance_m))
        });
        let right_boxes = rb
            .iter()
            .flat_map(|b| lc.iter().map(|c| b.distance_to_capsule(c).distance_m));
        caps.chain(left_boxes)
            .chain(right_boxes)
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::placement;
    use crate::timeline::{Activity, ArmTimeline, Segment, Timeline};
    use crate::verify::{VerifyParams, verify};

    /// Each arm's joints with its pen tip 30 mm above canvas point `at_mm[side]`.
    fn above(p: &Placement, at_mm: PerArm<[f64; 2]>) -> PerArm<Joints> {
        PerArm::from_fn(|side| {
            let mut pose = p.world_from_tip_on_canvas(side, at_mm[side], 0.0);
            pose.translation.vector.z += 0.03;
            p.ik_tip(side, &pose, &p.arm(side).home).unwrap()
        })
    }

    #[test]
    fn pens_at_one_point_overlap_by_both_pen_radii_at_least() {
        let p = placement();
        let c = p.cell();
        let mid = [0.5 * c.canvas.width_mm, 0.5 * c.canvas.height_mm];
        let q = above(p, PerArm::new(mid, mid));
        let d_mm = ArmsDistance::new(p).distance_m(p, &q.left, &q.right) * 1e3;
        assert!(d_mm <= -2.0 * c.pen.radius_mm + 1e-9, "{d_mm} mm");
    }

    #[test]
    fn the_distance_is_the_verifications_closest_approach_of_two_standing_arms() {
        let p = placement();
        let mut arms = ArmsDistance::new(p);
        for x_mm in [(30.0, 130.0), (60.0, 110.0), (20.0, 180.0)] {
            let q = above(p, PerArm::new([x_mm.0, 100.0], [x_mm.1, 120.0]));
            let tl = Timeline {
                arms: PerArm::from_fn(|side| ArmTimeline {
                    side,
                    segments: vec![Segment {
                        t0_s: 0.0,
                        duration_s: 0.1,
                        activity: Activity::Wait,
                        path: None,
                        q_start: q[side],
                        shared: false,
                        clearance_mm: 0.0,
                        zones: Vec::new(),
                    }],
                    q0: q[side],
                }),
            };
            let report = verify(&tl, p, &VerifyParams::for_placement(p)).unwrap();
            let d_mm = arms.distance_m(p, &q.left, &q.right) * 1e3;
            assert!(
                (d_mm - report.arm_arm.distance_mm).abs() < 1e-9,
                "{x_mm:?}: {d_mm} mm, verified {:?}",
                report.arm_arm
            );
        }
    }
}
