//! Forward kinematics of a [`RobotModel`]: every link frame from the URDF chain, and the tool
//! flange / pen tip through the DH model (the two agree; see the tests). The maps themselves
//! (a URDF joint's transform, the DH table's) are the model's; this module only composes them.

use nalgebra::{Isometry3, UnitQuaternion};

use crate::model::{Joints, RobotModel, root_from_tool0_through};
use crate::pose::Pose;

impl RobotModel {
    /// Pose of every link of the chain in the root link's frame (`root_from_link`), indexed
    /// like [`RobotModel::links`], computed through the URDF joint origins and axes.
    pub fn link_poses(&self, q: &Joints) -> Vec<Pose> {
        let mut out = Vec::with_capacity(self.links().len());
        self.link_poses_into(q, &mut out);
        out
    }

    /// Like [`RobotModel::link_poses`], reusing `out`.
    pub fn link_poses_into(&self, q: &Joints, out: &mut Vec<Pose>) {
        out.clear();
        out.resize(self.links().len(), Isometry3::identity());
        for cj in self.chain() {
            let mut pose = out[cj.parent_link] * cj.parent_from_joint;
            if let Some((axis, j)) = cj.actuated {
                pose *= UnitQuaternion::from_axis_angle(&axis, q[j]);
            }
            out[cj.child_link] = pose;
        }
    }

    /// `root_from_tool0` through the URDF chain (slower than [`RobotModel::tool0_pose`]).
    pub fn tool0_pose_chain(&self, q: &Joints) -> Pose {
        root_from_tool0_through(self.chain(), q)
    }

    /// `root_from_tool0` through the DH model derived from the URDF.
    pub fn tool0_pose(&self, q: &Joints) -> Pose {
        self.geometry().root_from_tool0(q)
    }

    /// `root_from_tip` for a tool whose tip is at `tool0_from_tip`.
    pub fn tip_pose(&self, q: &Joints, tool0_from_tip: &Pose) -> Pose {
        self.tool0_pose(q) * tool0_from_tip
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::model::{DhParams, JOINTS};
    use nalgebra::Vector3;
    use proptest::prelude::*;

    /// UR's published UR5e DH table, typed here only to check the URDF against it.
    const PUBLISHED: DhParams = DhParams {
        d1: 0.1625,
        a2: -0.425,
        a3: -0.3922,
        d4: 0.1333,
        d5: 0.0997,
        d6: 0.0996,
    };

    #[test]
    fn tool0_at_zero_matches_published_value() {
        let m = RobotModel::ur5e("").unwrap();
        for pose in [
            m.tool0_pose(&[0.0; JOINTS]),
            m.tool0_pose_chain(&[0.0; JOINTS]),
        ] {
            let t = pose.translation.vector;
            let want = Vector3::new(-0.8172, -0.2329, 0.0628);
            assert!((t - want).norm() < 1e-12, "{t:?}");
        }
    }

    #[test]
    fn link_poses_end_at_tool0() {
        let m = RobotModel::ur5e("").unwrap();
        let q = [0.3, -1.0, 1.2, 0.4, -0.5, 2.0];
        let poses = m.link_poses(&q);
        let tool = m.tool0_pose_chain(&q);
        assert!((poses[7].translation.vector - tool.translation.vector).norm() < 1e-12);
        assert!(poses[0].translation.vector.norm() < 1e-15);
        // shoulder link sits d1 above the base regardless of q
        assert!((poses[1].translation.vector - Vector3::new(0.0, 0.0, 0.1625)).norm() < 1e-12);
    }

    proptest! {
        #[test]
        fn urdf_fk_equals_published_dh_fk(q in proptest::array::uniform6(-std::f64::consts::TAU..std::f64::consts::TAU)) {
            let m = RobotModel::ur5e("").unwrap();
            let urdf = m.tool0_pose_chain(&q);
            let dh = PUBLISHED.fk(&q);
            prop_assert!((urdf.translation.vector - dh.translation.vector).norm() < 1e-12);
            prop_assert!(crate::pose::rotation_angle_between(&urdf.rotation, &dh.rotation) < 1e-9);
        }
    }
}
