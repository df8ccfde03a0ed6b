"""`ldcore.schedule(plan, cell) -> Schedule` over ld-sched: every stroke scheduled once in
plan order per arm, the summary, the joint samples, run.mcap and URScript, the errors, and
the same run as `ld-cli run` on the same plan."""

from __future__ import annotations

import json
import math
import re
import typing
from pathlib import Path
from typing import Any

import ldcore
import numpy as np
import pytest
from ldcore import (
    InvalidParameterError,
    KinematicsError,
    LdIOError,
    ScheduleError,
    ScheduleParameterError,
    UnreachableError,
)
from ldcore.cell.program import Activity
from support.cli import run_cli_json
from support.scenes import astronaut_plan, astronaut_scene

# the activities the executor's typed programs know (ldcore.cell.program): the binding's
# names must be among them
ACTIVITIES = set(typing.get_args(Activity))
SUMMARY_KEYS = {
    "arms",
    "makespan_s",
    "two_arm_makespan_s",
    "single_arm_makespan_s",
    "single_arm_method",
    "makespan_ratio",
    "strokes",
    "shared_strokes",
    "serialised_strokes",
    "rounds",
    "pen_changes",
    "retreats",
    "drawn_ahead",
    "band_to_other",
    "parked_for_other",
    "paint_order",
    "one_arm_fallback",
    "pen_up_travel_mm",
    "pen_down_mm",
    "wait_s",
    "time_s",
    "min_separation",
    "arm_margin_mm",
    "min_table_clearance",
    "min_canvas_clearance",
    "verified_samples",
    "sample_interval_s",
    "max_joint_speed",
}
PARAMS = {
    "centre_band_mm",
    "clearance_mm",
    "arm_margin_mm",
    "table_margin_mm",
    "sample_interval_s",
    "table_z_m",
    "max_rounds",
    "single_arm",
    "arms",
    "keep_paint_order",
}
N = 60


def same(a: object, b: object) -> bool:
    """Equal, numbers to 1e-12 relative, through dicts and lists."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float | int) and isinstance(b, float | int) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)
    return a == b


@pytest.fixture(scope="module")
def plan() -> ldcore.Plan:
    return astronaut_plan(8, n=N, k=3, seed=1)  # 64x64


@pytest.fixture(scope="module")
def sched(plan: ldcore.Plan) -> ldcore.Schedule:
    # both arms, each its half: the default (on the small built-in canvas one arm alone may
    # be faster, which arms="auto" would pick)
    return ldcore.schedule(plan)


def test_every_stroke_once_in_plan_order(plan: ldcore.Plan, sched: ldcore.Schedule) -> None:
    assert len(sched) == len(plan) == N
    assert sched.plan is plan
    arm = sched.stroke_arm
    assert arm.shape == (N,) and arm.dtype == np.uint8 and set(arm.tolist()) <= {0, 1}
    start, end = sched.stroke_start_s, sched.stroke_end_s
    assert start.shape == end.shape == (N,)
    assert np.all(end > start) and np.all(start >= 0)
    assert sched.stroke_shared.dtype == np.bool_ and sched.stroke_shared.shape == (N,)
    seen = []
    for i, timeline in enumerate((sched.left, sched.right)):
        strokes = timeline.strokes
        assert strokes.tolist() == np.flatnonzero(arm == i).tolist(), "plan order per arm"
        assert np.all(np.diff(start[strokes]) > 0), "drawn one after another"
        seen += strokes.tolist()
        acts = timeline.segment_activity
        assert set(acts) <= ACTIVITIES
        is_stroke = np.array([a == "stroke" for a in acts])
        assert timeline.segment_stroke[is_stroke].tolist() == strokes.tolist()
        assert np.all(timeline.segment_stroke[~is_stroke & ~np.isin(acts, ["travel"])] == -1)
        np.testing.assert_allclose(timeline.segment_start_s[is_stroke], start[strokes])
        np.testing.assert_allclose(timeline.segment_end_s[is_stroke], end[strokes])
        # back to back from t = 0
        s0, s1 = timeline.segment_start_s, timeline.segment_end_s
        assert s0[0] == 0 and np.allclose(s0[1:], s1[:-1])
        assert math.isclose(s1[-1], timeline.end_s) and acts[-1] == "home"
        is_rack = np.array([a.startswith("rack_") for a in acts])
        assert np.all(timeline.segment_color[is_rack] >= 0)
        assert np.all(timeline.segment_color[~is_rack] == -1)
        # a pick is the motion down and the standing while the gripper closes: one run
        picks = sum(a == "rack_pick" and (i == 0 or acts[i - 1] != a) for i, a in enumerate(acts))
        assert picks == timeline.pen_changes == sched.summary["pen_changes"][timeline.side]
    assert sorted(seen) == list(range(N)), "every stroke exactly once"


def test_summary(sched: ldcore.Schedule) -> None:
    s = sched.summary
    assert set(s) == SUMMARY_KEYS
    assert s["strokes"]["left"] + s["strokes"]["right"] == N
    assert s["makespan_s"] == sched.makespan_s > 0
    assert math.isclose(sched.makespan_s, max(sched.left.end_s, sched.right.end_s))
    assert s["single_arm_makespan_s"] > 0
    assert math.isclose(s["makespan_ratio"], s["makespan_s"] / s["single_arm_makespan_s"])
    assert s["rounds"] >= 1 and 0 <= s["serialised_strokes"] <= N
    assert s["pen_changes"]["left"] >= 1 and s["pen_changes"]["right"] >= 1
    assert s["min_separation"]["distance_mm"] >= s["arm_margin_mm"] == 35.0
    assert 0 < s["max_joint_speed"]["fraction_of_limit"] <= 1 + 1e-9
    assert s["verified_samples"] >= s["makespan_s"] / s["sample_interval_s"]
    for key in ("pen_up_travel_mm", "pen_down_mm", "wait_s"):
        assert s[key]["left"] >= 0 and s[key]["right"] >= 0
    assert set(sched.params) == PARAMS
    assert s["arms"] == "both" and s["two_arm_makespan_s"] == s["makespan_s"]
    for side in ("left", "right"):
        use = s["time_s"][side]
        assert set(use) == {"drawing", "travel", "pen_changes", "retreats", "waiting", "home"}
        assert math.isclose(sum(use.values()), getattr(sched, side).end_s, rel_tol=1e-9)
        assert math.isclose(use["waiting"], s["wait_s"][side], rel_tol=1e-12)
    assert (
        sched.params
        == ldcore.default_schedule_params()
        == ldcore.default_schedule_params(ldcore.Cell.default())
    )
    assert sched.params["arms"] == "both"
    assert sched.params["max_rounds"] == 4 and sched.params["single_arm"] is True
    assert sched.cell.to_toml() == ldcore.Cell.default().to_toml()
    assert "makespan" in repr(sched)


def test_min_separation_details(sched: ldcore.Schedule) -> None:
    m = sched.min_separation
    summary = sched.summary["min_separation"]
    assert m["distance_mm"] == summary["distance_mm"] >= m["margin_mm"]
    assert m["between"] == summary["between"] and "left_" in m["between"]
    assert list(m["point_m"]) == summary["point_m"]
    assert 0 <= m["time_s"] <= sched.makespan_s
    for side in ("left", "right"):
        a = m[side]
        assert a["q"].shape == (6,)
        assert a["activity"] in ACTIVITIES
        assert a["stroke"] is None or 0 <= a["stroke"] < N


def test_joint_samples(sched: ldcore.Schedule) -> None:
    limits = ldcore.ur5e.limits
    left, right = sched.left, sched.right
    assert (left.side, right.side) == ("left", "right") and left.dt_s == 0.05
    t = left.times_s
    assert np.array_equal(t, right.times_s)
    assert t[0] == 0 and math.isclose(t[-1], sched.makespan_s)
    assert np.allclose(np.diff(t)[:-1], 0.05) and 0 < np.diff(t)[-1] <= 0.05 + 1e-12
    for arm in (left, right):
        q = arm.q
        assert q.shape == (len(t), 6) and q.dtype == np.float64
        assert not q.flags.writeable
        assert np.all(q >= limits.lower - 1e-9) and np.all(q <= limits.upper + 1e-9)
        # joint speeds between samples within the URDF limits
        assert np.all(np.abs(np.diff(q, axis=0)) / 0.05 <= limits.velocity + 1e-6)
        tip = arm.tip_m
        assert tip.shape == (len(t), 3) and np.all(tip[:, 2] >= -1e-6)
    # another rate: the same motion
    l2, r2 = sched.sample(0.1)
    assert l2.dt_s == 0.1 and len(l2.times_s) == math.ceil(sched.makespan_s / 0.1) + 1
    k = min(len(l2.times_s) - 1, (len(t) - 1) // 2)
    np.testing.assert_allclose(l2.q[:k], left.q[: 2 * k : 2], atol=1e-9)
    np.testing.assert_allclose(r2.q[:k], right.q[: 2 * k : 2], atol=1e-9)
    assert l2.strokes.tolist() == left.strokes.tolist()
    assert "samples" in repr(l2)


def test_same_run_as_the_cli(plan: ldcore.Plan, sched: ldcore.Schedule, tmp_path: Path) -> None:
    plan.to_mcap(tmp_path / "plan.mcap")
    out = tmp_path / "run"
    cli = run_cli_json("run", str(tmp_path / "plan.mcap"), "-o", str(out))
    assert cli["strokes_total"] == N
    assert math.isclose(cli["makespan_s"], sched.makespan_s, rel_tol=1e-12)
    ours = sched.summary
    m = cli["min_separation"]
    assert math.isclose(m["distance_mm"], sched.min_separation["distance_mm"], rel_tol=1e-12)
    assert (m["time_s"], m["between"]) == (
        ours["min_separation"]["time_s"],
        ours["min_separation"]["between"],
    )
    for key in SUMMARY_KEYS:
        assert same(cli[key], ours[key]), (key, cli[key], ours[key])
    manifest = json.loads((out / "scripts" / "scripts.json").read_text())
    assert manifest["run_id"] == cli["run_id"]
    for side in ("left", "right"):
        whole = sched.urscript(side, run_id=cli["run_id"])
        texts = [(out / "scripts" / p["file"]).read_text() for p in manifest[side]["parts"]]
        for text in texts:
            run_id = re.search(r'^  LD_RUN_ID = "([0-9a-f]{32})"$', text, re.M)
            assert run_id is not None and run_id[1] == cli["run_id"]
        if len(texts) == 1:
            # a program that fits in one part is the whole program, as the binding writes it
            assert texts[0] == whole
        else:
            # the parts hold the whole program's moves and sync points, in order (each part
            # after the first starts with one more move, to where the one before ended)
            moves = [motions(t) for t in texts]
            assert [m for k, ms in enumerate(moves) for m in ms[(k > 0) :]] == motions(whole)
            syncs = [ln for t in texts for ln in t.splitlines() if ln.startswith("  ld_sync(")]
            assert syncs == [ln for ln in whole.splitlines() if ln.startswith("  ld_sync(")]


def test_keep_paint_order_as_the_cli(
    plan: ldcore.Plan, sched: ldcore.Schedule, tmp_path: Path
) -> None:
    # kept: no stroke goes down over one of another colour before that one has ended, where
    # the default run lays some early (the two arms draw at the same time)
    kept = ldcore.schedule(plan, keep_paint_order=True)
    assert kept.params["keep_paint_order"] is True
    assert sched.params["keep_paint_order"] is False
    order, default = kept.summary["paint_order"], sched.summary["paint_order"]
    assert order["covered_pairs"] == default["covered_pairs"] > 0
    assert default["out_of_order"] > 0, default
    assert order["out_of_order"] == 0 and order["pixels_changed"] == 0, order
    # the switch of `ld-cli run --keep-paint-order`: the same run
    plan.to_mcap(tmp_path / "plan.mcap")
    cli = run_cli_json(
        "run", str(tmp_path / "plan.mcap"), "-o", str(tmp_path / "run"), "--keep-paint-order"
    )  # fmt: skip
    for key in SUMMARY_KEYS:
        assert same(cli[key], kept.summary[key]), (key, cli[key], kept.summary[key])
    # a boolean, not anything with a truth value
    with pytest.raises(TypeError):
        ldcore.schedule(plan, keep_paint_order=1)


def test_urscript_parts_are_the_clis(
    plan: ldcore.Plan, sched: ldcore.Schedule, tmp_path: Path
) -> None:
    plan.to_mcap(tmp_path / "plan.mcap")
    out = tmp_path / "run"
    given = "00112233445566778899aabbccddeeff"
    run_cli_json(
        "run", str(tmp_path / "plan.mcap"), "-o", str(out), "--run-id", given,
        "--max-moves-per-part", "120", "--sync", "10.0.0.7:4000",
    )  # fmt: skip
    scripts = out / "scripts"
    parts = sched.urscript_parts(sync="10.0.0.7:4000", run_id=given, max_moves_per_part=120)
    assert parts["manifest"] == json.loads((scripts / "scripts.json").read_text())
    on_disk = sorted(p.name for p in scripts.glob("*.script"))
    assert sorted(parts["files"]) == on_disk and len(on_disk) > 2, on_disk
    for name, text in parts["files"].items():
        assert text == (scripts / name).read_text(), name
    # the default: parts of at most 2000 moves, the same plan hash as the whole programs
    whole = sched.urscript_parts(run_id=given)
    assert whole["manifest"]["max_moves_per_part"] == 2000
    assert whole["manifest"]["plan_hash"] == parts["manifest"]["plan_hash"]
    for bad in (0, 19, 2001):
        with pytest.raises(ScheduleParameterError) as e:
            sched.urscript_parts(max_moves_per_part=bad)
        assert e.value.parameter == "max_moves_per_part"
    # parts of 20 cannot hold a stroke polyline of more moves than that
    with pytest.raises(ldcore.ScheduleError) as too_long:
        sched.urscript_parts(max_moves_per_part=20)
    assert too_long.value.reason == "part too long", too_long.value
    d = too_long.value.details
    assert d["max_moves"] == 20 and d["moves"] > 20
    assert too_long.value.arm == d["file"].split(".")[0]


def motions(text: str) -> list[str]:
    """A program's motion statements, comments dropped."""
    lines = (ln.split("#")[0].strip() for ln in text.splitlines())
    return [ln for ln in lines if ln.startswith(("movel(", "movej("))]


def test_to_mcap(sched: ldcore.Schedule, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = tmp_path / "run.mcap"
    sched.to_mcap(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summ = reader.get_summary()
        assert summ is not None and summ.chunk_indexes and summ.statistics is not None
        topics = {c.topic: c.id for c in summ.channels.values()}
        counts = summ.statistics.channel_message_counts
        assert counts[topics["/plan/stroke"]] == N and counts[topics["/plan/meta"]] == 1
        # joint states on the same times as the timelines' default 20 Hz samples
        assert counts[topics["/left/joint_states"]] == len(sched.left.times_s)
        assert counts[topics["/right/joint_states"]] == counts[topics["/tf"]]
        assert sorted(a.name for a in reader.iter_attachments()) == [
            "left_ur5e.urdf",
            "right_ur5e.urdf",
        ]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert math.isclose(float(meta["run_summary"]["makespan_s"]), sched.makespan_s)
    slow = tmp_path / "slow.mcap"
    sched.to_mcap(str(slow), rate_hz=2.0)
    with open(slow, "rb") as f:
        summ = make_reader(f).get_summary()
        assert summ is not None and summ.statistics is not None
        topics = {c.topic: c.id for c in summ.channels.values()}
        n = summ.statistics.channel_message_counts[topics["/left/joint_states"]]
        assert n == math.ceil(sched.makespan_s * 2.0) + 1
    with pytest.raises(ScheduleParameterError) as e:
        sched.to_mcap(tmp_path / "x.mcap", rate_hz=0.0)
    assert e.value.parameter == "rate_hz"
    with pytest.raises(LdIOError):
        sched.to_mcap(tmp_path / "missing" / "dir" / "run.mcap")


def test_urscript(sched: ldcore.Schedule) -> None:
    for side in ("left", "right"):
        text = sched.urscript(side)
        assert text.startswith(f"def {side}_drawing():") and "# layered-depth" in text
        assert "movel" in text and "movej" in text
    with pytest.raises(ValueError, match="left"):
        sched.urscript("middle")
    # where the handshake coordinator is
    text = sched.urscript("left", sync="10.0.0.7:4000")
    assert 'LD_SYNC_HOST = "10.0.0.7"' in text and "LD_SYNC_PORT = 4000" in text
    assert 'LD_SYNC_HOST = "192.168.1.100"' in sched.urscript("right")
    assert "LD_SYNC_PORT = 30100" in sched.urscript("right", sync="pc-1")
    for bad in ("", "host:99999", 'a"b', "h:p"):
        with pytest.raises(ScheduleParameterError) as e:
            sched.urscript("left", sync=bad)
        assert e.value.parameter == "sync"
    # one run id for both arms of a schedule unless given; the plan hash is the same anyway
    ids = {
        side: re.findall(r'^  LD_(?:RUN_ID|PLAN_HASH) = "(\w+)"$', sched.urscript(side), re.M)
        for side in ("left", "right")
    }
    assert ids["left"] == ids["right"] and len(ids["left"]) == 2, ids
    given = "0123456789abcdef0123456789abcdef"
    assert f'LD_RUN_ID = "{given}"' in sched.urscript("right", run_id=given)
    for bad in ("", "xyz", given + "0"):
        with pytest.raises(ScheduleParameterError) as e:
            sched.urscript("left", run_id=bad)
        assert e.value.parameter == "run_id"


def test_parameters(plan: ldcore.Plan, sched: ldcore.Schedule) -> None:
    with pytest.raises(TypeError):
        ldcore.schedule(plan, clearence_mm=60.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        ldcore.schedule(plan, None, 60.0)  # type: ignore[misc]
    cases: list[tuple[dict[str, Any], str]] = [
        ({"clearance_mm": -1.0}, "clearance_mm"),
        ({"centre_band_mm": math.nan}, "centre_band_mm"),
        ({"sample_interval_s": 0.0}, "sample_interval_s"),
        ({"arm_margin_mm": math.inf}, "arm_margin_mm"),
        ({"max_rounds": 0}, "max_rounds"),
        ({"arms": "middle"}, "arms"),
        # refused by ld-sched itself: the parking places are not that far apart
        ({"clearance_mm": 5000.0}, "clearance_mm"),
    ]
    for kwargs, name in cases:
        with pytest.raises(ScheduleParameterError) as e:
            ldcore.schedule(plan, **kwargs)
        err = e.value
        assert isinstance(err, ScheduleError) and isinstance(err, InvalidParameterError)
        assert isinstance(err, ValueError)
        assert err.parameter == name and err.reason == "parameter", kwargs
    for dt in (0.0, -1.0, 1e-9):
        with pytest.raises(ScheduleParameterError) as e:
            sched.sample(dt)
        assert e.value.parameter == "dt_s"
    # the message form of every range check (ld_kin::check)
    with pytest.raises(ScheduleParameterError) as e:
        sched.sample(-1.0)
    assert "dt_s: must be a finite number > 0 (got -1)" in str(e.value), e.value
    with pytest.raises(ScheduleParameterError) as e:
        sched.program("left", tolerance_mm=0.0)
    assert "tolerance_mm: must be a finite number > 0 (got 0)" in str(e.value), e.value
    # a parameter changes the run; single_arm=False skips the comparison
    quick = ldcore.schedule(plan, single_arm=False, max_rounds=2, arms="both")
    assert quick.params["single_arm"] is False and quick.params["max_rounds"] == 2
    assert quick.summary["single_arm_makespan_s"] is None
    assert math.isclose(quick.makespan_s, sched.makespan_s)
    banded = ldcore.schedule(plan, centre_band_mm=30.0, arms="both")
    assert banded.stroke_shared.sum() > 0
    assert banded.summary["shared_strokes"] == banded.stroke_shared.sum()


def test_one_arm_alone(plan: ldcore.Plan, sched: ldcore.Schedule) -> None:
    alone = ldcore.schedule(plan, arms="right")
    s = alone.summary
    assert s["arms"] == "right" and s["two_arm_makespan_s"] is None
    assert s["strokes"] == {"left": 0, "right": N}
    assert alone.left.strokes.size == 0 and alone.right.strokes.tolist() == list(range(N))
    assert s["pen_changes"]["left"] == 0 and s["time_s"]["left"]["drawing"] == 0
    assert set(alone.stroke_arm.tolist()) == {1}
    assert s["min_separation"]["distance_mm"] >= s["arm_margin_mm"]
    # auto: both arms, or the one arm alone when that is faster — never slower than both
    auto = ldcore.schedule(plan, arms="auto")
    a = auto.summary
    assert a["arms"] in ("both", "left", "right")
    assert math.isclose(a["two_arm_makespan_s"], sched.makespan_s, rel_tol=1e-12)
    assert auto.makespan_s <= sched.makespan_s + 1e-9
    if a["arms"] != "both":
        assert auto.makespan_s < sched.makespan_s
        assert a["strokes"][a["arms"]] == N


def test_rack_without_slot(plan: ldcore.Plan, sched: ldcore.Schedule) -> None:
    text = ldcore.Cell.default().to_toml()
    text = text.replace("slots = 8", "slots = 1")
    assert text.count("slots = 1") == 2
    cell = ldcore.Cell.from_toml(text)
    # ld-sched checks the left arm's strokes first, then the right arm's
    color, arm = plan.color, sched.stroke_arm
    side = 0 if np.any(color[arm == 0] >= 1) else 1
    wanted = np.flatnonzero((arm == side) & (color >= 1))
    with pytest.raises(ScheduleError, match="no slot") as e:
        ldcore.schedule(plan, cell)
    err = e.value
    assert not isinstance(err, ScheduleParameterError)
    assert err.reason == "no rack slot" and err.arm == ("left", "right")[side]
    first_color = int(color[wanted].min())
    assert err.details["slots"] == 1 and err.details["color"] == first_color
    uses = wanted[color[wanted] == first_color]
    # the rack check counts the strokes of the arm's half; the schedule's dispatch may give the
    # arm band strokes of the other half too (to the arm that holds their pen), never fewer
    assert err.stroke == int(uses[0]) and 1 <= err.details["strokes"] <= len(uses)


def test_unreachable_cell(plan: ldcore.Plan) -> None:
    text = ldcore.Cell.default().to_toml()
    lines = [
        "origin_m = [1.5, -0.1, 0.0]" if line.startswith("origin_m = [-0.08") else line
        for line in text.splitlines()
    ]
    cell = ldcore.Cell.from_toml("\n".join(lines))
    with pytest.raises(UnreachableError) as e:
        ldcore.schedule(plan, cell)
    assert isinstance(e.value, KinematicsError)


def test_unsafe_run(plan: ldcore.Plan) -> None:
    # verified against a margin far above the clearance the scheduler is told to keep, with
    # no retry (a margin given alone is also what the scheduler plans with)
    with pytest.raises(ScheduleError, match="unsafe run") as e:
        ldcore.schedule(
            plan, arm_margin_mm=400.0, clearance_mm=38.0, max_rounds=1, single_arm=False
        )
    err = e.value
    assert err.reason == "unsafe"
    d: dict[str, Any] = err.details
    assert d["distance_mm"] < d["required_mm"] and d["rounds"] == 1 and d["violations"] > 0
    assert len(d["point_m"]) == 3 and d["time_s"] >= 0


CELLS = Path(__file__).resolve().parents[2] / "crates" / "ld-sched" / "cells"


@pytest.mark.parametrize("seed", range(6))
def test_every_cell_schedules_varied_plans(seed: int) -> None:
    """Plans of different sizes, colour counts and orders schedule and verify on every cell the
    project ships (a 40-stroke plan once got the arms stuck making room for each other)."""
    scene = astronaut_scene((4, 8)[seed % 2])
    n = (40, 120, 250)[seed % 3]
    plan = ldcore.plan(scene, n=n, k=(2, 3, 4)[seed % 3], seed=seed, group_colors=seed % 2 == 1)
    for cell in (
        ldcore.Cell.default(),
        ldcore.Cell.from_file(CELLS / "wide.toml"),
        ldcore.Cell.from_file(CELLS / "parallel.toml"),
    ):
        s = ldcore.schedule(plan, cell, single_arm=False).summary
        assert s["strokes"]["left"] + s["strokes"]["right"] == n
        assert s["min_separation"]["distance_mm"] >= s["arm_margin_mm"]
