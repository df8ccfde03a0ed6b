//! Where the two arms wait for each other: schedules a plan on both arms and prints, per arm,
//! the waits grouped by what comes before and after them and what the other arm is doing
//! meanwhile (count and total seconds). With a third argument it also lists every wait
//! longer than 3 s, with both pen tips in canvas mm.
//!
//! ```sh
//! cargo run --release -p ld-sched --example waits -- PLAN [CELL.toml] [--list]
//! ```
#![allow(missing_docs, clippy::print_stdout)]

mod common;

use std::collections::BTreeMap;

use common::{Scheduled, or_exit, schedule_both};
use ld_kin::Side;
use ld_sched::timeline::{Activity, ArmTimeline};
use nalgebra::Point3;

/// The activity's name without its fields.
fn kind(a: Option<&Activity>) -> String {
    a.map(|a| format!("{a:?}"))
        .unwrap_or_default()
        .split([' ', '{'])
        .next()
        .unwrap_or("")
        .to_string()
}

fn activity_at(arm: &ArmTimeline, t: f64) -> Option<&Activity> {
    arm.segments
        .iter()
        .find(|s| s.t0_s <= t && s.t1_s() > t)
        .map(|s| &s.activity)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(plan) = args.get(1) else {
        eprintln!("usage: waits PLAN [CELL.toml] [--list]");
        std::process::exit(2);
    };
    let list = args.iter().any(|a| a == "--list");
    let cell_path = args.get(2).filter(|a| *a != "--list");
    let Scheduled { placement, run, .. } =
        or_exit(schedule_both(plan, cell_path.map(String::as_str)));
    let timeline = &run.schedule.timeline;
    let canvas_from_world = placement.world_from_canvas().inverse();
    let tip_mm = |side: Side, t: f64| {
        let q = timeline.arm(side).q_at(t);
        let tip = placement.arm(side).world_from_tip(&q).translation.vector;
        let p = canvas_from_world * Point3::from(tip);
        (p.x * 1e3, p.y * 1e3)
    };
    let mut groups: BTreeMap<(String, String, String, String), (usize, f64)> = BTreeMap::new();
    for side in Side::BOTH {
        let segs = &timeline.arm(side).segments;
        for (i, s) in segs.iter().enumerate() {
            if s.activity != Activity::Wait {
                continue;
            }
            let mid_s = s.t0_s + 0.5 * s.duration_s;
            let before = kind(
                i.checked_sub(1)
                    .and_then(|k| segs.get(k))
                    .map(|s| &s.activity),
            );
            let after = kind(segs.get(i + 1).map(|s| &s.activity));
            let other = kind(activity_at(timeline.arm(side.other()), mid_s));
            let g = groups
                .entry((
                    side.name().into(),
                    before.clone(),
                    after.clone(),
                    other.clone(),
                ))
                .or_default();
            g.0 += 1;
            g.1 += s.duration_s;
            if list && s.duration_s > 3.0 {
                let (x, y) = tip_mm(side, s.t0_s);
                let (ox, oy) = tip_mm(side.other(), mid_s);
                println!(
                    "{side} waits {:.1} s at {:.0} s, tip ({x:.0}, {y:.0}) mm, other ({ox:.0}, {oy:.0}) mm {other}; after {before}, before {after}",
                    s.duration_s, s.t0_s
                );
            }
        }
    }
    println!("arm | before | after | other arm meanwhile | waits | total s");
    for ((side, before, after, other), (n, total)) in &groups {
        println!("{side} | {before} | {after} | {other} | {n} | {total:.0}");
    }
}
