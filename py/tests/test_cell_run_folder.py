"""``python -m ldcore.cell run RUN`` runs the programs ``ld-cli run`` wrote into the run folder
(``executor/``), exactly: a run made with ``--centre-band-mm 20 --arms both --no-single-arm``
is executed as scheduled — its steps are that run's programs, not those of the default
settings, and the simulated controllers move through exactly those motions. A folder made for
another cell, with a program edited, a file missing or files of two runs is refused with one
line naming the file and what differs (exit 2).

And the contract between ld-sched's serialization of a program and the typed steps of
``ldcore.cell.program``: every step kind and every field the Rust side writes is one the
Python side reads, and a program with a field more (a new one on the Rust side), one renamed,
an unknown kind or a value of another type fails when it is loaded, naming the step."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

import ldcore
import pytest
from ldcore import _ldcore
from ldcore.cell import (
    ArmProgram,
    Executor,
    Movej,
    Movel,
    RunFolderError,
    RunPrograms,
    SimController,
    check_controllers,
    load_run,
)
from ldcore.cell.program import STEP_KINDS, Activity, Phase
from ldcore.sync import ARMS
from support.cli import run_cli_ok
from support.scenes import astronaut_plan

RUN_ID = "0123456789abcdef0123456789abcdef"
OPTIONS = {"centre_band_mm": 20.0, "arms": "both", "single_arm": False}
WIDE_CELL = Path(__file__).resolve().parents[2] / "crates" / "ld-sched" / "cells" / "wide.toml"


@pytest.fixture(scope="module")
def plan() -> ldcore.Plan:
    return astronaut_plan(8, n=24, k=3, seed=1)


@pytest.fixture(scope="module")
def folder(plan: ldcore.Plan, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The run folder of the plan with the centre band, both arms, no single-arm figure."""
    tmp = tmp_path_factory.mktemp("banded")
    plan.to_mcap(tmp / "plan.mcap")
    out = tmp / "run"
    run_cli_ok(
        "run", str(tmp / "plan.mcap"), "-o", str(out), "--run-id", RUN_ID,
        "--centre-band-mm", "20", "--arms", "both", "--no-single-arm",
    )  # fmt: skip
    return out


def scheduled(plan: ldcore.Plan, **params: Any) -> RunPrograms:
    s = ldcore.schedule(plan, **params)
    return RunPrograms.from_dicts({side: s.program(side) for side in ARMS})


def test_the_executor_runs_the_run_folder_as_scheduled(
    plan: ldcore.Plan, folder: Path, tmp_path: Path
) -> None:
    programs = load_run(folder)
    assert programs.run_id == RUN_ID and programs.cell_hash is not None
    banded, default = scheduled(plan, **OPTIONS), scheduled(plan)
    for side in ARMS:
        assert programs[side] == banded[side], f"{side}: not the run's program"
    assert any(banded[s] != default[s] for s in ARMS), "the options change nothing here"
    # the controllers move through exactly the programs' motions, in order
    work = tmp_path / "run"
    shutil.copytree(folder, work)
    sims = {
        s: SimController(s, time_scale=400.0, seed=i, q=list(programs[s].start_q))
        for i, s in enumerate(ARMS)
    }
    check_controllers(programs, sims)
    out = Executor(programs, sims, work).run()
    assert out.finished, out.fault
    for side in ARMS:
        prog = programs[side]
        planned: list[tuple[str, tuple[tuple[float, ...], ...]]] = []
        for s in prog.steps:
            if isinstance(s, Movej):
                planned.append(("movej", s.q))
            elif isinstance(s, Movel):
                planned.append(("movel", s.poses))
        moved = [(m.kind, m.targets if m.kind == "movej" else m.poses) for m in sims[side].log]
        assert moved == planned, side


def copy_of(folder: Path, tmp: Path) -> Path:
    dest = tmp / "run"
    shutil.copytree(folder, dest)
    return dest


def edit_a_number(path: Path) -> None:
    text = path.read_text()
    at = text.index('"speed_rad_s":') + len('"speed_rad_s":')
    path.write_text(text[:at] + "9" + text[at:])


def other_run_id(path: Path) -> None:
    summary = json.loads(path.read_text())
    summary["run_id"] = "f" * 32
    path.write_text(json.dumps(summary))


@pytest.mark.parametrize(
    ("spoil", "file", "says"),
    [
        (edit_a_number, "executor/left.json", "edited since ld-cli run wrote it"),
        (Path.unlink, "executor/right.json", "missing"),
        (Path.unlink, "executor/programs.json", "missing"),
        (Path.unlink, "run_summary.json", "missing"),
        (other_run_id, "run_summary.json", f"run id {'f' * 32}, executor/programs.json has"),
    ],
)
def test_a_folder_that_is_not_the_run_is_refused_naming_the_file(
    folder: Path, tmp_path: Path, spoil: Callable[[Path], object], file: str, says: str
) -> None:
    work = copy_of(folder, tmp_path)
    spoil(work / file)
    with pytest.raises(RunFolderError) as info:
        load_run(work)
    assert info.value.path == str(work / file)
    assert str(info.value).startswith(f"{work / file}: ") and says in str(info.value)


def test_a_run_made_for_another_cell_is_refused(folder: Path) -> None:
    with pytest.raises(RunFolderError) as info:
        load_run(folder, WIDE_CELL)
    message = str(info.value)
    assert message.startswith(f"{folder / 'executor/programs.json'}: made for another cell (")
    assert "in the cell given): give the cell the run was made with (--cell)" in message
    # the key that differs, with both values (the wide cell moves the arms' bases apart)
    assert "arms.left.base_origin_m = [-0.52,0.0,0.0] there, [-0.62,0.0,0.0]" in message


def test_the_command_line_refuses_a_folder_in_one_line(folder: Path, tmp_path: Path) -> None:
    work = copy_of(folder, tmp_path)
    edit_a_number(work / "executor/left.json")
    cmd = [sys.executable, "-m", "ldcore.cell", "run", str(work), "--simulate"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert f"{work / 'executor/left.json'}: " in res.stderr
    assert not (work / "cell_state.json").exists(), "nothing ran"
    cmd[4] = str(folder)
    res = subprocess.run([*cmd, "--cell", str(WIDE_CELL)], capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "executor/programs.json: made for another cell" in res.stderr


# ---- the contract: ld-sched's serialization and the typed steps ----


def raw_programs(folder: Path) -> dict[str, dict[str, Any]]:
    """Each arm's program as ld-sched wrote it, parsed JSON."""
    _, files = _ldcore.read_run_programs(folder)
    return {arm: json.loads(files[arm][1]) for arm in ARMS}


def field_names(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_every_kind_and_field_ld_sched_writes_is_a_typed_one(folder: Path) -> None:
    raw = raw_programs(folder)
    kinds: set[str] = set()
    phases: set[str] = set()
    activities: set[str] = set()
    for arm in ARMS:
        assert set(raw[arm]) == field_names(ArmProgram), arm
        for step in raw[arm]["steps"]:
            kind = step["kind"]
            kinds.add(kind)
            assert set(step) - {"kind"} == field_names(STEP_KINDS[kind]), kind
            phases.update([step["phase"]] if "phase" in step else [])
            activities.update([step["activity"]] if "activity" in step else [])
    # every kind the Python side knows is one this run has (so the checks above saw it)
    assert kinds == set(STEP_KINDS)
    assert phases == set(typing.get_args(Phase))
    assert activities <= set(typing.get_args(Activity)) and "travel" in activities
    # and the typed program is the data: loading keeps every value
    for arm in ARMS:
        typed = ArmProgram.from_json(raw[arm], arm)
        assert typed.start_q == tuple(raw[arm]["start_q"])
        for t, r in zip(typed.steps, raw[arm]["steps"], strict=True):
            assert {"kind": r["kind"], **json.loads(json.dumps(dataclasses.asdict(t)))} == r


def first_step(raw: dict[str, Any], kind: str) -> tuple[int, dict[str, Any]]:
    return next((i, s) for i, s in enumerate(raw["steps"]) if s["kind"] == kind)


def test_a_program_ld_sched_would_write_otherwise_fails_when_loaded(folder: Path) -> None:
    left = raw_programs(folder)["left"]

    def refused(edit: Callable[[dict[str, Any]], object]) -> str:
        data = json.loads(json.dumps(left))
        edit(data)
        with pytest.raises(RunFolderError) as info:
            ArmProgram.from_json(data, "left.json")
        return str(info.value)

    i, _ = first_step(left, "grip")
    message = refused(lambda d: d["steps"][i].update(force_n=20.0))  # a new field
    assert message == (
        f"left.json: steps[{i}] (grip): unknown 'force_n' (a program of another version?)"
    )
    j, _ = first_step(left, "movej")
    message = refused(lambda d: d["steps"][j].update(speed=d["steps"][j].pop("speed_rad_s")))
    assert f"steps[{j}] (movej): unknown 'speed' and no 'speed_rad_s'" in message
    message = refused(lambda d: d["steps"][j].update(kind="servoj"))
    assert f"steps[{j}]: step of kind 'servoj': this executor knows movej, movel" in message
    k, _ = first_step(left, "movel")
    message = refused(lambda d: d["steps"][k].update(phase="hover"))
    assert f"steps[{k}] (movel).phase: expected one of descend, approach, draw, lift" in message
    message = refused(lambda d: d["steps"][k]["poses"][0].pop())
    assert f"steps[{k}] (movel).poses[0]: expected 6 values, got 5" in message
    message = refused(lambda d: d["steps"][i].update(close=1))
    assert f"steps[{i}] (grip).close: expected true or false, got 1" in message
    message = refused(lambda d: d.pop("tcp"))
    assert message.startswith("left.json: no 'tcp'")
    message = refused(lambda d: d.update(side="middle"))
    assert "side: expected one of left, right, got 'middle'" in message
