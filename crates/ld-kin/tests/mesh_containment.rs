//! Every vertex of Universal Robots' UR5e collision meshes (`shapes/meshes/*.stl`, copied from
//! `Universal_Robots_ROS2_Description` 2.4.5 with their BSD-3 licence, `shapes/LICENSE-UR-meshes`)
//! lies inside its link's fitted capsules, in the URDF link frame. Prints, per link, the
//! worst (smallest) margin and how far the shapes reach beyond the mesh. A missing mesh file
//! fails the test.

use std::path::PathBuf;

use ld_kin::ArmShapes;
use ld_kin::nalgebra::{Rotation3, Vector3};

const PI: f64 = std::f64::consts::PI;

/// Where each mesh sits in its link frame (UR's `ur_macro.xacro` origins): link, file, xyz, rpy.
const MESH_ORIGINS: [(&str, &str, [f64; 3], [f64; 3]); 7] = [
    ("base_link", "base.stl", [0.0, 0.0, 0.0], [0.0, 0.0, PI]),
    (
        "shoulder_link",
        "shoulder.stl",
        [0.0, 0.0, 0.0],
        [0.0, 0.0, PI],
    ),
    (
        "upper_arm_link",
        "upperarm.stl",
        [0.0, 0.0, 0.138],
        [PI / 2.0, 0.0, -PI / 2.0],
    ),
    (
        "forearm_link",
        "forearm.stl",
        [0.0, 0.0, 0.007],
        [PI / 2.0, 0.0, -PI / 2.0],
    ),
    (
        "wrist_1_link",
        "wrist1.stl",
        [0.0, 0.0, -0.127],
        [PI / 2.0, 0.0, 0.0],
    ),
    (
        "wrist_2_link",
        "wrist2.stl",
        [0.0, 0.0, -0.0997],
        [0.0, 0.0, 0.0],
    ),
    (
        "wrist_3_link",
        "wrist3.stl",
        [0.0, 0.0, -0.0989],
        [PI / 2.0, 0.0, 0.0],
    ),
];

/// The vertices of a binary STL (80-byte header, u32 count, 50 bytes per triangle).
fn read_stl_vertices(path: &PathBuf) -> Vec<Vector3<f64>> {
    let data = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(data.len() >= 84, "{}: too short", path.display());
    let n = u32::from_le_bytes([data[80], data[81], data[82], data[83]]) as usize;
    assert_eq!(data.len(), 84 + 50 * n, "{}: size", path.display());
    let f = |o: usize| f32::from_le_bytes([data[o], data[o + 1], data[o + 2], data[o + 3]]) as f64;
    let mut out = Vec::with_capacity(3 * n);
    for t in 0..n {
        let rec = 84 + 50 * t + 12; // skip the normal
        for v in 0..3 {
            let o = rec + 12 * v;
            out.push(Vector3::new(f(o), f(o + 4), f(o + 8)));
        }
    }
    out
}

/// The largest margin by which any vertex may lie outside (numerical rounding of f32 STL
/// coordinates): none.
const TOLERANCE_M: f64 = 0.0;

#[test]
fn every_mesh_vertex_lies_inside_its_links_shapes() {
    let shapes = ArmShapes::ur5e().unwrap();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("shapes/meshes");
    let mut failures = Vec::new();
    for (link, file, xyz, rpy) in MESH_ORIGINS {
        let caps = &shapes
            .link(link)
            .unwrap_or_else(|| panic!("no shapes for {link}"))
            .capsules;
        assert_eq!(shapes.link(link).unwrap().mesh, file);
        let link_from_mesh = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        let verts: Vec<Vector3<f64>> = read_stl_vertices(&dir.join(file))
            .into_iter()
            .map(|v| link_from_mesh * v + Vector3::from(xyz))
            .collect();
        assert!(!verts.is_empty(), "{file}: no vertices");
        // the worst vertex: how far inside its best capsule (margin ≥ 0 means inside)
        let margin = |v: &Vector3<f64>| {
            caps.iter()
                .map(|c| -c.signed_distance_m(v))
                .fold(f64::NEG_INFINITY, f64::max)
        };
        let worst_m = verts.iter().map(margin).fold(f64::INFINITY, f64::min);
        // how much bigger the shapes are: per direction of 26 axes and diagonals, how much
        // farther the capsules reach than the mesh (support-function overshoot)
        let mut overshoot_mm = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if (dx, dy, dz) == (0, 0, 0) {
                        continue;
                    }
                    let d = Vector3::new(dx as f64, dy as f64, dz as f64).normalize();
                    let mesh = verts.iter().map(|v| v.dot(&d)).fold(f64::MIN, f64::max);
                    let shape = caps
                        .iter()
                        .map(|c| c.a_m.dot(&d).max(c.b_m.dot(&d)) + c.radius_m)
                        .fold(f64::MIN, f64::max);
                    overshoot_mm.push((shape - mesh) * 1e3);
                }
            }
        }
        let mean = overshoot_mm.iter().sum::<f64>() / overshoot_mm.len() as f64;
        let max = overshoot_mm.iter().cloned().fold(f64::MIN, f64::max);
        println!(
            "{link:15} {file:13} {:5} vertices, {} capsule(s): worst margin {:+.3} mm; reach beyond the mesh over 26 directions mean {mean:.1} mm, max {max:.1} mm",
            verts.len(),
            caps.len(),
            worst_m * 1e3,
        );
        if worst_m < -TOLERANCE_M {
            failures.push(format!("{link}: a vertex {:.3} mm outside", -worst_m * 1e3));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
