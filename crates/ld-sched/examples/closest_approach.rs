//! Draws the two arms of a verified run at their closest approach, from the collision model
//! (the capsules fitted to UR's meshes, the tool's shapes and the pens): a top view and a
//! front view, orthographic, 1 px per mm, as a PNG.
//!
//! ```sh
//! cargo run --release -p ld-sched --example closest_approach -- PLAN OUT.png [CELL.toml]
//! ```
//!
//! The left arm is blue, the right arm orange (darker: further from the viewer), the pens
//! dark, the paper white; a red ring marks the midpoint of the closest pair. It prints the
//! closest approach (distance, time, which shapes) on stdout.
#![allow(missing_docs, clippy::print_stdout)]

mod common;

use common::{Scheduled, or_exit, schedule_both};
use image::{Rgb, RgbImage};
use ld_kin::Side;
use ld_sched::body::ArmBody;
use ld_sched::capsules::{Capsule, Cuboid};
use nalgebra::Vector3;

/// A view: which world axes run right and up in the picture, and towards the viewer.
struct View {
    right: usize,
    up: usize,
    /// The axis towards the viewer and its sign.
    toward: (usize, f64),
    /// World range shown (m): right axis, up axis.
    range: [[f64; 2]; 2],
}

const PX_PER_M: f64 = 1000.0;

struct Solid<'a> {
    shape: Shape<'a>,
    colour: [f64; 3],
}

enum Shape<'a> {
    Capsule(&'a Capsule),
    Cuboid(&'a Cuboid),
}

/// Depth (towards the viewer, m) of the shape's surface seen at picture point (u, v), if any.
fn depth_at(shape: &Shape<'_>, view: &View, u: f64, v: f64) -> Option<f64> {
    let (k, sign) = view.toward;
    match shape {
        Shape::Capsule(c) => {
            let (a, b) = (c.a, c.b);
            let (au, av, bu, bv) = (a[view.right], a[view.up], b[view.right], b[view.up]);
            let (du, dv) = (bu - au, bv - av);
            let l2 = du * du + dv * dv;
            let t = if l2 > 0.0 {
                (((u - au) * du + (v - av) * dv) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (pu, pv) = (au + du * t, av + dv * t);
            let d2 = (u - pu).powi(2) + (v - pv).powi(2);
            let r2 = c.radius_m * c.radius_m;
            (d2 <= r2).then(|| sign * (a[k] + (b[k] - a[k]) * t) + (r2 - d2).sqrt())
        }
        Shape::Cuboid(b) => {
            // a ray from far in front of the picture, along -toward, through the box's slabs
            let mut o = Vector3::zeros();
            o[view.right] = u;
            o[view.up] = v;
            o[k] = sign * 10.0;
            let mut dir = Vector3::zeros();
            dir[k] = -sign;
            let inv = b.rotation.inverse();
            let (lo, ld) = (inv * (o - b.centre), inv * dir);
            let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..3 {
                if ld[i].abs() < 1e-12 {
                    if lo[i].abs() > b.half_m[i] {
                        return None;
                    }
                } else {
                    let (ta, tb) = (
                        (-b.half_m[i] - lo[i]) / ld[i],
                        (b.half_m[i] - lo[i]) / ld[i],
                    );
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
            }
            (t0 <= t1).then_some(10.0 - t0)
        }
    }
}

fn render(
    img: &mut RgbImage,
    y0: u32,
    view: &View,
    solids: &[Solid<'_>],
    canvas: [[f64; 2]; 2],
    mark: [f64; 3],
) {
    let [[r0, r1], [u0, u1]] = view.range;
    let w = ((r1 - r0) * PX_PER_M) as u32;
    let h = ((u1 - u0) * PX_PER_M) as u32;
    let (dmin, dmax) = (-0.1, 0.9);
    for py in 0..h {
        for px in 0..w {
            let u = r0 + (f64::from(px) + 0.5) / PX_PER_M;
            let v = u1 - (f64::from(py) + 0.5) / PX_PER_M;
            let on_paper = (canvas[0][0]..=canvas[0][1]).contains(&u)
                && (canvas[1][0]..=canvas[1][1]).contains(&v);
            let mut colour = if on_paper {
                [255.0; 3]
            } else {
                [222.0, 222.0, 216.0]
            };
            let mut best = f64::NEG_INFINITY;
            for s in solids {
                if let Some(d) = depth_at(&s.shape, view, u, v)
                    && d > best
                {
                    best = d;
                    let shade = 0.55 + 0.45 * ((d - dmin) / (dmax - dmin)).clamp(0.0, 1.0);
                    colour = s.colour.map(|c| c * shade);
                }
            }
            let dm = ((u - mark[view.right]).powi(2) + (v - mark[view.up]).powi(2)).sqrt();
            if (0.009..0.013).contains(&dm) {
                colour = [230.0, 0.0, 0.0];
            }
            img.put_pixel(px, y0 + py, Rgb(colour.map(|c| c.clamp(0.0, 255.0) as u8)));
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let [_, plan, out, rest @ ..] = args.as_slice() else {
        eprintln!("usage: closest_approach PLAN OUT.png [CELL.toml]");
        std::process::exit(2);
    };
    let Scheduled {
        cell,
        placement,
        run,
    } = or_exit(schedule_both(plan, rest.first().map(String::as_str)));
    let c = &run.report.arm_arm;
    println!(
        "closest approach {:.1} mm at t = {:.2} s: {} (margin {} mm)",
        c.distance_mm, c.time_s, c.what, cell.safety.arm_margin_mm
    );
    let mut shapes = Vec::new();
    for side in Side::BOTH {
        let q = run.schedule.timeline.arm(side).q_at(c.time_s);
        let mut body = ArmBody::new(&placement, side);
        let (mut caps, mut boxes) = (Vec::new(), Vec::new());
        body.shapes_into(&placement, &q, &mut caps, &mut boxes);
        shapes.push((side, body, caps, boxes));
    }
    let mut solids = Vec::new();
    for (side, body, caps, boxes) in &shapes {
        let base = match side {
            Side::Left => [70.0, 120.0, 230.0],
            Side::Right => [245.0, 150.0, 50.0],
        };
        for (cap, part) in caps.iter().zip(&body.parts) {
            let colour = if part.pen { [60.0, 60.0, 60.0] } else { base };
            solids.push(Solid {
                shape: Shape::Capsule(cap),
                colour,
            });
        }
        for b in boxes {
            solids.push(Solid {
                shape: Shape::Cuboid(b),
                colour: base.map(|x| 0.8 * x),
            });
        }
    }
    let wfc = placement.world_from_canvas().translation.vector;
    let (wm, hm) = (cell.canvas.width_mm * 1e-3, cell.canvas.height_mm * 1e-3);
    let top = View {
        right: 0,
        up: 1,
        toward: (2, 1.0),
        range: [[-0.75, 0.75], [-0.35, 0.35]],
    };
    let front = View {
        right: 0,
        up: 2,
        toward: (1, -1.0),
        range: [[-0.75, 0.75], [-0.05, 0.85]],
    };
    let width = (1.5 * PX_PER_M) as u32;
    let mut img = RgbImage::new(width, (1.6 * PX_PER_M) as u32 + 10);
    let paper_top = [[wfc.x, wfc.x + wm], [wfc.y, wfc.y + hm]];
    render(&mut img, 0, &top, &solids, paper_top, c.point_m);
    for px in 0..width {
        for py in 700..710 {
            img.put_pixel(px, py, Rgb([255, 255, 255]));
        }
    }
    // the paper seen edge-on: 2 mm thick
    let paper_front = [[wfc.x, wfc.x + wm], [wfc.z - 0.002, wfc.z]];
    render(&mut img, 710, &front, &solids, paper_front, c.point_m);
    or_exit(img.save(out).map_err(|e| format!("{out}: {e}")));
    println!("wrote {out}");
}
