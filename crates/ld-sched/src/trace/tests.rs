//! Tests of run.mcap: its topics, one joint state per tick, the stroke levels, the robot
//! descriptions, extra joint series, the per-arm stroke record and the sample rate.

use std::collections::BTreeMap;

use foxglove::messages::{JointStates, PointCloud};
use ld_core::plan_io::{META_TOPIC, STROKE_TOPIC};
use ld_kin::{JOINTS, Joints, Side};

use super::encode::ns;
use super::levels::CLOUD_STRIDE;
use super::*;
use crate::error::SchedError;
use crate::testing::{placement, plan};
use crate::{RunParams, run};

#[test]
fn run_mcap_has_the_documented_topics_and_one_joint_state_per_tick() {
    let (plan, p) = (plan(), placement());
    let mut params = RunParams::for_placement(p);
    params.single_arm = false;
    let run = run(plan, p, &params).unwrap();
    let trace = TraceParams {
        rate_hz: 10.0,
        ..TraceParams::default()
    };
    let bytes = run_mcap_bytes(plan, p, &run, &trace).unwrap();
    let mut times: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.log_time, m.publish_time);
        times
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.log_time);
    }
    let topics: Vec<&str> = times.keys().map(String::as_str).collect();
    let levels = StrokeLevels::for_strokes(plan.strokes.len()).levels;
    assert!(levels >= 1);
    let level_topics: Vec<String> = (0..levels).map(StrokeLevels::topic).collect();
    let mut expected_topics = vec![
        "/canvas/image",
        "/left/joint_states",
        "/left/joint_states/ros2",
        "/left/robot_description",
        META_TOPIC,
        STROKE_TOPIC,
        "/right/joint_states",
        "/right/joint_states/ros2",
        "/right/robot_description",
        STROKE_ARM_TOPIC,
        "/scene",
        "/tf",
    ];
    expected_topics.extend(level_topics.iter().map(String::as_str));
    expected_topics.sort_unstable();
    assert_eq!(topics, expected_topics);
    let ticks = run.schedule.timeline.sample_times(0.1);
    let expected: Vec<u64> = ticks.iter().map(ns).collect();
    for topic in [
        "/left/joint_states",
        "/right/joint_states",
        "/left/joint_states/ros2",
        "/right/joint_states/ros2",
        "/tf",
    ] {
        assert_eq!(
            times[topic], expected,
            "{topic}: one message per tick, in order"
        );
    }
    assert_eq!(
        expected.last().copied(),
        Some(ns(run.schedule.timeline.makespan_s()))
    );
    assert_eq!(times[STROKE_TOPIC].len(), plan.strokes.len());
    assert_eq!(times[STROKE_ARM_TOPIC], times[STROKE_TOPIC]);
    assert_eq!(times[META_TOPIC], [0]);
    // the static scene, then each stroke when it is finished
    assert_eq!(times["/scene"].len(), 1 + plan.strokes.len());
    for side in Side::BOTH {
        assert_eq!(times[&robot_description_topic(side)], [0]);
    }
}

/// Replays the level updates of `n` finished strokes: what each level shows at the end.
fn levels_after(n: usize) -> Vec<std::ops::Range<usize>> {
    let mut shown = vec![0..0; StrokeLevels::for_strokes(n).levels];
    for k in 1..=n {
        for (level, range) in StrokeLevels::updates(k) {
            shown[level] = range;
        }
    }
    shown
}

#[test]
fn the_stroke_levels_together_show_exactly_the_strokes_finished_so_far() {
    for n in 0..=300 {
        let mut covered: Vec<usize> = levels_after(n).into_iter().flatten().collect();
        covered.sort_unstable();
        assert_eq!(covered, (0..n).collect::<Vec<_>>(), "after {n} strokes");
    }
    // each stroke is written about log2(N) / 2 times
    let n = 2000;
    let written: usize = (1..=n)
        .flat_map(StrokeLevels::updates)
        .map(|(_, r)| r.len())
        .sum();
    assert!(written <= n * 6, "{written} stroke copies for {n} strokes");
    assert_eq!(StrokeLevels::for_strokes(2000).levels, 11);
    assert_eq!(StrokeLevels::for_strokes(1).levels, 1);
    assert_eq!(StrokeLevels::for_strokes(0).levels, 0);
}

/// The points of the last message on each of `topics` (foxglove.PointCloud, 16 bytes each).
fn last_cloud_points(bytes: &[u8], topics: &[String]) -> usize {
    use foxglove::Decode;
    let mut last: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        if topics.contains(&m.channel.topic) {
            let cloud = PointCloud::decode(m.data.as_ref()).unwrap();
            assert_eq!(cloud.point_stride as usize, CLOUD_STRIDE);
            last.insert(m.channel.topic.clone(), cloud.data.len() / CLOUD_STRIDE);
        }
    }
    last.values().sum()
}

#[test]
fn the_last_stroke_clouds_hold_every_point_of_the_plan() {
    let (plan, p) = (plan(), placement());
    let run = run(plan, p, &RunParams::for_placement(p)).unwrap();
    let bytes = run_mcap_bytes(plan, p, &run, &TraceParams::default()).unwrap();
    let levels = StrokeLevels::for_strokes(plan.strokes.len()).levels;
    let topics: Vec<String> = (0..levels).map(StrokeLevels::topic).collect();
    let points: usize = plan.strokes.iter().map(|s| s.points.len()).sum();
    assert_eq!(last_cloud_points(&bytes, &topics), points);
}

#[test]
fn robot_descriptions_are_cdr_strings_holding_each_arms_urdf() {
    let (plan, p) = (plan(), placement());
    let run = run(plan, p, &RunParams::for_placement(p)).unwrap();
    let bytes = run_mcap_bytes(plan, p, &run, &TraceParams::default()).unwrap();
    let mut seen = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let Some(side) = Side::BOTH
            .into_iter()
            .find(|&s| m.channel.topic == robot_description_topic(s))
        else {
            continue;
        };
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(
            (schema.name.as_str(), schema.encoding.as_str()),
            ("std_msgs/msg/String", "ros2msg")
        );
        assert_eq!(m.channel.message_encoding, "cdr");
        assert_eq!(&m.data[..4], &[0, 1, 0, 0]);
        let (text, _): (String, usize) =
            cdr_encoding::from_bytes::<String, byteorder::LittleEndian>(&m.data[4..]).unwrap();
        let robot = urdf_rs::read_from_string(&text).unwrap();
        assert_eq!(robot.name, format!("{}ur5e", side.prefix()));
        let links = p.arm(side).model.links();
        for link in links {
            assert!(
                robot.links.iter().any(|l| l.name == link.name),
                "{}",
                link.name
            );
        }
        seen += 1;
    }
    assert_eq!(seen, 2);
}

#[test]
fn joint_series_are_written_in_both_encodings_in_time_order() {
    let (plan, p) = (plan(), placement());
    let run = run(plan, p, &RunParams::for_placement(p)).unwrap();
    let makespan = run.schedule.timeline.makespan_s();
    // a series running past the end of the run, as a simulation may
    let samples: Vec<(f64, Joints)> = (0..=50)
        .map(|k| {
            let t = makespan * 1.2 * f64::from(k) / 50.0;
            (t, [0.1 * t, -1.0, 1.0, 0.0, 0.5, f64::from(k)])
        })
        .collect();
    let trace = TraceParams {
        joint_series: vec![JointSeries {
            topic: "/sim/left/joint_states".into(),
            side: Side::Left,
            samples: samples.clone(),
        }],
        ..TraceParams::default()
    };
    let bytes = run_mcap_bytes(plan, p, &run, &trace).unwrap();
    let mut fg = Vec::new();
    let mut ros = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/sim/left/joint_states" => {
                use foxglove::Decode;
                let js = JointStates::decode(m.data.as_ref()).unwrap();
                let names: Vec<&str> = js.joints.iter().map(|j| j.name.as_str()).collect();
                assert_eq!(names[2], "left_elbow_joint");
                assert!(js.joints.iter().all(|j| j.velocity.is_none()));
                fg.push((m.log_time, js.joints[5].position.unwrap()));
            }
            "/sim/left/joint_states/ros2" => {
                assert_eq!(
                    m.channel.schema.as_ref().unwrap().name,
                    "sensor_msgs/msg/JointState"
                );
                ros.push(m.log_time);
            }
            _ => {}
        }
    }
    let expected: Vec<(u64, f64)> = samples.iter().map(|(t, q)| (ns(*t), q[5])).collect();
    assert_eq!(fg, expected);
    assert_eq!(ros, expected.iter().map(|e| e.0).collect::<Vec<_>>());
    // bad series are refused
    for bad in [
        vec![(1.0, [0.0; JOINTS]), (0.5, [0.0; JOINTS])],
        vec![(f64::NAN, [0.0; JOINTS])],
        vec![(0.0, [f64::INFINITY; JOINTS])],
    ] {
        let trace = TraceParams {
            joint_series: vec![JointSeries {
                topic: "/sim/left/joint_states".into(),
                side: Side::Left,
                samples: bad,
            }],
            ..TraceParams::default()
        };
        assert!(matches!(
            run_mcap_bytes(plan, p, &run, &trace),
            Err(SchedError::Param {
                name: "joint_series",
                ..
            })
        ));
    }
}

#[test]
fn the_rate_is_lowered_for_long_runs_unless_given() {
    let t = TraceParams::default();
    assert_eq!(t.effective_rate_hz(10.0), 20.0);
    assert_eq!(t.effective_rate_hz(1e4), t.max_ticks as f64 / 1e4);
    let given = TraceParams::at_rate(Some(50.0)).unwrap();
    assert_eq!(given.effective_rate_hz(1e6), 50.0);
    assert!(TraceParams::at_rate(Some(0.0)).is_err());
    assert!(TraceParams::at_rate(Some(f64::NAN)).is_err());
}

#[test]
fn the_stroke_arm_record_gives_each_arms_strokes_in_the_order_it_drew_them() {
    let (plan, p) = (plan(), placement());
    let mut params = RunParams::for_placement(p);
    params.single_arm = false;
    let run = run(plan, p, &params).unwrap();
    let bytes = run_mcap_bytes(plan, p, &run, &TraceParams::default()).unwrap();
    let logged = logged_stroke_arms(&bytes).unwrap().unwrap();
    let sched = &run.schedule;
    let mut seen = vec![0usize; plan.strokes.len()];
    for side in Side::BOTH {
        let mut expected: Vec<usize> = (0..plan.strokes.len())
            .filter(|&i| sched.assignments[i].side == side)
            .collect();
        expected.sort_by(|&a, &b| {
            let t = |i: usize| sched.stroke_times_s[i].start_s;
            t(a).total_cmp(&t(b)).then(a.cmp(&b))
        });
        assert!(!expected.is_empty(), "{side} arm draws strokes");
        assert_eq!(logged[side], expected, "{side}");
        for &i in &logged[side] {
            seen[i] += 1;
        }
    }
    assert!(seen.iter().all(|&n| n == 1), "every stroke once: {seen:?}");
    // a plan.mcap has no such record; bytes that are not MCAP neither
    let plan_bytes = ld_core::plan_io::plan_to_mcap_bytes(plan, &|i| i as u64).unwrap();
    assert!(logged_stroke_arms(&plan_bytes).unwrap().is_none());
    assert!(logged_stroke_arms(b"{}").unwrap().is_none());
}
