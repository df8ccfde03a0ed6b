"""The handshake coordinator's command line (``python -m ldcore.sync``, run from the file
itself: standard library only) and the run folder it reads: the manifest ``scripts.json`` and
the parts it lists, checked before anything listens. Then the real URScript programs: two
simulated controllers run the ``ld_sync`` calls of each arm's parts as URScript would (hello,
report, wait while the other arm is behind, ``part`` or ``bye``), with random delays between
them. Both must finish, and no arm may pass a sync point before the other has reported what it
needs."""

from __future__ import annotations

import json
import os
import random
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from ldcore.sync import ARMS, FAULT, Arm, fnv1a64, other_arm, read_run
from support.scripts import write_parts as support_write_parts
from support.sync_peer import (
    LEFT,
    PLAN_HASH,
    RIGHT,
    RUN_ID,
    Part,
    Start,
    coordinators,
    wait_until,
)

PY_ROOT = Path(__file__).resolve().parents[1]
SYNC_PY = PY_ROOT / "python" / "ldcore" / "sync.py"
DEMO_CELL = PY_ROOT.parent / "crates" / "ld-sched" / "cells" / "wide.toml"
SYNC = re.compile(r"^\s*ld_sync\((\d+), (\d+)\)\s*$")


@pytest.fixture
def start() -> Iterator[Start]:
    yield from coordinators()


# ---- the command line, run from the file itself (standard library only) ----


def write_parts(
    folder: Path,
    port: int,
    counts: dict[str, int],
    run_id: str = RUN_ID,
    override: dict[str, dict[str, str]] | None = None,
) -> Path:
    return support_write_parts(folder, port, counts, run_id, PLAN_HASH, override)


def test_fnv1a64_is_the_manifests_hash() -> None:
    # the reference values of FNV-1a 64
    assert fnv1a64(b"") == "cbf29ce484222325"
    assert fnv1a64(b"a") == "af63dc4c8601ec8c"


def test_read_run_takes_the_parts_from_the_manifest(tmp_path: Path) -> None:
    write_parts(tmp_path, 30999, {"left": 3, "right": 1})
    for folder in (tmp_path, tmp_path / "scripts"):
        run = read_run(folder)
        assert run.ids == read_run(tmp_path).ids and run.ids.run_id == RUN_ID
        assert [p.name for p in run.parts["left"]] == [
            "left.001.script",
            "left.002.script",
            "left.003.script",
        ]
        assert run.windows == {"left": 6, "right": 2}


@pytest.mark.parametrize(
    ("spoil", "message"),
    [
        (lambda d: (d / "left.002.script").unlink(), "cannot read"),
        (lambda d: (d / "left.002.script").write_text("def x():\nend\n"), "size or hash"),
        (
            lambda d: (d / "left.001.script").write_bytes(
                (d / "left.001.script").read_bytes().replace(b"ld_sync(1", b"ld_sync(7")
            ),
            "size or hash",
        ),
        (
            lambda d: (d / "scripts.json").write_text(
                (d / "scripts.json").read_text().replace('"part": 2', '"part": 3')
            ),
            "part 2 is missing",
        ),
        (lambda d: (d / "scripts.json").write_text("{"), "cannot read"),
    ],
)
def test_a_bad_manifest_is_refused(
    tmp_path: Path, spoil: Callable[[Path], object], message: str
) -> None:
    scripts = write_parts(tmp_path, 30999, {"left": 3, "right": 1})
    spoil(scripts)
    with pytest.raises(ValueError, match=message):
        read_run(tmp_path)


def test_command_line_runs_a_program_in_parts(tmp_path: Path) -> None:
    port = free_port()
    write_parts(tmp_path, port, {"left": 2, "right": 1})
    p = sync_cli("--run", str(tmp_path), "--left", LEFT, "--right", RIGHT, "--part-timeout", "9")
    try:
        wait_listening(port)
        right = Part.start(port, "right")
        left = Part.start(port, "left", 1, 0)
        right.report(1, 3)
        left.report(1, 0)
        left.report(2, 0)
        left.end(2)
        left = Part.start(port, "left", 2, 2)
        left.report(3, 0)
        assert right.other_reaches(3) == 3
        left.report(4, 0)
        right.report(2, 0)
        left.bye()
        right.bye()
        _, err = p.communicate(timeout=20)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert "parts left 2, right 1" in err
    assert "run complete: left 4, right 2" in err
    state = json.loads((tmp_path / "sync_state.json").read_text())
    assert state["complete"] is True and state["arms"]["left"]["done"] == 4


def test_command_line_resumes_from_its_state_file(tmp_path: Path) -> None:
    port = free_port()
    write_parts(tmp_path, port, {"left": 2, "right": 1})
    args = ("--run", str(tmp_path), "--left", LEFT, "--right", RIGHT)
    p = sync_cli(*args)
    try:
        wait_listening(port)
        right = Part.start(port, "right")
        left = Part.start(port, "left")
        left.report(1, 0)
        right.report(1, 0)
        wait_until(lambda: '"done": 1' in (tmp_path / "sync_state.json").read_text())
        left.close()  # a protective stop: the program ended mid-part
        assert right.other_reaches(2) == -1
    finally:
        p.send_signal(2)
        _, err = p.communicate(timeout=20)
    assert p.returncode == 3, err
    # a fresh start would overwrite where the arms stand: refused
    again = sync_cli(*args)
    _, err = again.communicate(timeout=20)
    assert again.returncode == 2
    assert "did not finish: resume it (--resume)" in err and len(err.strip().splitlines()) == 1
    p = sync_cli(*args, "--resume", str(tmp_path / "sync_state.json"))
    try:
        wait_listening(port)
        left = Part.start(port, "left", 1, 1)  # part 1 entered at its window 1
        right = Part.start(port, "right", 1, 1)
        left.report(2, 0)
        assert right.other_reaches(2) == 2
        left.end(2)
        left = Part.start(port, "left", 2, 2)
        for arm in (left, right):
            arm.report(2 + (arm is left), 0)
            arm.bye()
        _, err = p.communicate(timeout=20)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert "resuming: left part 1 at 1, right part 1 at 1" in err


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sync_cli(*args: str) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.Popen(
        [sys.executable, str(SYNC_PY), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def wait_listening(port: int) -> None:
    """Waits until the coordinator started as a process listens on ``port``."""
    deadline = time.monotonic() + 20
    while True:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1, source_address=(
                "127.0.0.5", 0)):  # fmt: skip
                return  # a stranger's connection: refused unread
        except ConnectionRefusedError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def play_one_part_each(port: int) -> None:
    """Both arms' one part (two windows each) to its end, the right arm waiting once for the
    left's second window."""
    wait_listening(port)
    c = {arm: Part.start(port, arm) for arm in ARMS}
    c["right"].report(1, 2)
    for k in (1, 2):
        c["left"].report(k, 0)
    assert c["right"].other_reaches(2) == 2
    c["right"].report(2, 0)
    for arm in ARMS:
        c[arm].bye()


def test_command_line_runs_a_run_folder_to_the_end(tmp_path: Path) -> None:
    port = free_port()
    write_parts(tmp_path, port, {"left": 1, "right": 1})
    p = sync_cli("--run", str(tmp_path), "--left", LEFT, "--right", RIGHT)
    try:
        play_one_part_each(port)
        _, err = p.communicate(timeout=20)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert f"listening on 127.0.0.1:{port} for left {LEFT}, right {RIGHT}" in err
    assert "run complete: left 2, right 2" in err
    assert all(re.match(r"^\d{4}-\d\d-\d\dT[\d:.]+Z ldcore.sync: ", ln) for ln in err.splitlines())


def test_command_line_with_ids_and_a_fault(tmp_path: Path) -> None:
    port = free_port()
    p = sync_cli(
        "--port", str(port), "--left", LEFT, "--right", RIGHT,
        "--run-id", RUN_ID, "--plan-hash", PLAN_HASH, "--timeout", "0.5",
    )  # fmt: skip
    try:
        wait_listening(port)
        left = Part.start(port, "left")
        assert left.link is not None
        assert left.link.answer(timeout=5) == FAULT, "left's silence is a fault"
        time.sleep(0.2)
        assert p.poll() is None, "a faulted coordinator keeps holding"
    finally:
        p.send_signal(2)
        _, err = p.communicate(timeout=20)
    assert p.returncode == 3, err
    assert "FAULT: left: no line for 0.5 s" in err


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ({"right": {"LD_RUN_ID": '"0000"'}}, "disagree on LD_RUN_ID"),
        ({"left": {"LD_PLAN_HASH": '"ffff"'}}, "disagree on LD_PLAN_HASH"),
        ({"left": {"LD_RUN_ID": '"0000"'}, "right": {"LD_RUN_ID": '"0000"'}}, "differs"),
        ({}, None),
    ],
)
def test_command_line_refuses_scripts_of_two_runs(
    tmp_path: Path, override: dict[str, dict[str, str]], message: str | None
) -> None:
    write_parts(tmp_path, free_port(), {"left": 2, "right": 1}, override=override)
    if message is None:
        assert read_run(tmp_path).ids.run_id == RUN_ID
        assert read_run(tmp_path).windows == {"left": 4, "right": 2}
        return
    p = sync_cli("--run", str(tmp_path), "--left", LEFT, "--right", RIGHT)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 2
    assert message in err and len(err.strip().splitlines()) == 1


def test_a_folder_without_a_manifest_is_refused(tmp_path: Path) -> None:
    # the parts without scripts.json: nothing says which files are the run, in which order
    scripts = write_parts(tmp_path, free_port(), {"left": 1, "right": 1})
    (scripts / "scripts.json").unlink()
    with pytest.raises(ValueError, match="no scripts.json"):
        read_run(tmp_path)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--left", LEFT, "--right", LEFT, "--run-id", "a", "--plan-hash", "b"], "same address"),
        (["--left", LEFT, "--right", "controller-2", "--run-id", "a", "--plan-hash", "b"], "not"),
        (["--left", LEFT, "--right", RIGHT], "--run DIR, or both"),
        (["--right", RIGHT, "--run-id", "a", "--plan-hash", "b"], "--left"),
        (["--left", LEFT, "--right", RIGHT, "--run-id", "a b", "--plan-hash", "b"], "run id"),
    ],
)
def test_command_line_refuses_bad_arguments(args: list[str], message: str) -> None:
    p = sync_cli("--port", str(free_port()), *args)
    _, err = p.communicate(timeout=30)
    assert p.returncode == 2, err
    assert message in err


def test_importable_and_runnable_without_the_native_module() -> None:
    code = (
        "import sys, runpy; sys.modules['ldcore._ldcore'] = None\n"
        "import ldcore.sync\n"
        "sys.argv = ['ldcore.sync', '--help']\n"
        "runpy.run_module('ldcore.sync', run_name='__main__')\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=30,
        env={"PYTHONPATH": str(PY_ROOT / "python"), "PATH": "/usr/bin:/bin"},
    )
    assert r.returncode == 0, r.stderr
    assert "--left IP" in r.stdout and "--run DIR" in r.stdout


def test_command_line_refuses_a_port_in_use() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        p = sync_cli(
            "--host", "127.0.0.1", "--port", str(port), "--left", LEFT, "--right", RIGHT,
            "--run-id", RUN_ID, "--plan-hash", PLAN_HASH,
        )  # fmt: skip
        _, err = p.communicate(timeout=30)
    assert p.returncode == 2
    assert "cannot listen" in err and len(err.strip().splitlines()) == 1


# ---- the real scripts (native module) ----


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    try:
        import ldcore
        from support.scenes import astronaut_plan

        ldcore.Cell  # noqa: B018 - loads the native module
    except ImportError as e:
        from conftest import skip_or_fail

        skip_or_fail(f"ldcore._ldcore is not built: {e}")
    plan = astronaut_plan(8, n=40, k=3, seed=2)
    sched = ldcore.schedule(plan, ldcore.Cell.from_file(DEMO_CELL), arms="both")
    folder = tmp_path_factory.mktemp("run")
    scripts = folder / "scripts"
    scripts.mkdir()
    parts = sched.urscript_parts(sync="127.0.0.1:30999", run_id=RUN_ID)
    for name, text in parts["files"].items():
        (scripts / name).write_text(text)
    (scripts / "scripts.json").write_text(json.dumps(parts["manifest"]))
    return folder


def calls(text: str) -> list[tuple[int, int]]:
    return [(int(m[1]), int(m[2])) for m in map(SYNC.match, text.splitlines()) if m]


def test_scripts_carry_the_handshake(run_folder: Path) -> None:
    run = read_run(run_folder)
    assert run.ids.run_id == RUN_ID and len(run.ids.plan_hash) == 16
    assert (run.host, run.port) == ("127.0.0.1", 30999)
    for side in ARMS:
        done: list[int] = []
        waits = 0
        for n, path in enumerate(run.parts[side], start=1):
            assert path.name == f"{side}.{n:03}.script"
            text = path.read_text()
            name = f"{side}_drawing_{n:03}" if len(run.parts[side]) > 1 else f"{side}_drawing"
            assert text.startswith(f"def {name}():") and text.rstrip().endswith("end")
            assert 'str_cat("hello ' in text and f'LD_ARM = "{side}"' in text
            last = n == len(run.parts[side])
            assert ('ld_send("bye")' in text) == last, path.name
            # no open-loop waits in the program but the gripper's (the schedule holds the arm
            # in the slot for it); the link thread paces its beats
            start = text.index("  thread ld_link():")
            main = text[:start] + text[text.index("\n  end\n", start) :]
            sleeps = [ln for ln in main.splitlines() if "sleep(" in ln]
            assert all(ln.startswith("  sleep(0.5)  # the gripper ") for ln in sleeps), sleeps
            c = calls(text)
            done += [d for d, _ in c]
            waits += sum(1 for _, need in c if need > 0)
        assert done, "sync points"
        assert done == sorted(done) and len(set(done)) == len(done)
        assert waits > 0
        assert run.windows[side] == max(done)


def on_both_arms(target: Callable[[Arm, int], None], timeout_s: float) -> None:
    """Runs ``target(arm, k)`` for both arms at once (``k``: 0 left, 1 right), each in a thread
    of its own; fails with what either raised, or if either is still running after
    ``timeout_s`` (a deadlock)."""
    errors: list[BaseException] = []

    def run(side: Arm, k: int) -> None:
        try:
            target(side, k)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=run, args=(s, k)) for k, s in enumerate(ARMS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=timeout_s)
    assert not errors, errors
    assert not any(t.is_alive() for t in threads), "deadlock"


def run_controller(
    side: str,
    port: int,
    program: list[tuple[int, int]],
    seed: int,
    log: list[str],
    reported: dict[str, int],
    plan_hash: str,
) -> None:
    """What a controller does with its program's handshake (as the script's ld_sync)."""
    rng = random.Random(seed)
    c = Part.start(port, side, plan_hash=plan_hash)
    for done, need in program:
        time.sleep(rng.random() * 0.002)  # the motion before this point
        reported[side] = done
        c.report(done, need)
        wait_for_other(c, need)
        if need > 0:
            theirs = reported[other_arm(side)]
            assert theirs >= need, f"{side} passed {done} needing {need}, other sent {theirs}"
            log.append(f"{side} passed {done} needing {need}")
    c.bye()


def wait_for_other(c: Part, need: int) -> None:
    """What the program's ``ld_sync`` does: beats until the other arm has ``need``."""
    while (reply := c.beat(timeout=20)) != FAULT:
        assert isinstance(reply, int), reply
        if reply >= need:
            return
        time.sleep(0.001)
    pytest.fail("the coordinator faulted")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_two_controllers_finish_in_order(start: Start, run_folder: Path, seed: int) -> None:
    run = read_run(run_folder)
    port, progress, _ = start(plan_hash=run.ids.plan_hash, windows=run.windows)
    # every part's sync points in turn, over one connection (the coordinator is not told of
    # parts here: the parts' own reconnections are the next test's)
    programs = {side: [c for p in run.parts[side] for c in calls(p.read_text())] for side in ARMS}
    log: list[str] = []
    reported = dict.fromkeys(ARMS, 0)

    def target(side: Arm, k: int) -> None:
        run_controller(side, port, programs[side], seed * 10 + k, log, reported, run.ids.plan_hash)

    on_both_arms(target, timeout_s=60)
    deadline = time.monotonic() + 5
    while not progress.complete and time.monotonic() < deadline:
        time.sleep(0.01)
    assert progress.complete, progress.fault
    for side in ARMS:
        assert progress.done[side] == run.windows[side]
    assert any("passed" in line for line in log), "some arm had to wait"


# ---- the real scripts in parts (ld-cli run --max-moves-per-part) ----

PART_END = re.compile(r'"part (left|right) (\d+) (\d+)"')


@pytest.fixture(scope="module")
def parted_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from support.cli import run_cli_ok
    from support.scenes import write_astronaut_npz

    folder = tmp_path_factory.mktemp("parted")
    scene = write_astronaut_npz(folder / "scene.npz", 8)
    run_cli_ok(
        "run", "--scene", str(scene), "-n", "40", "-k", "3", "-o", str(folder), "--no-gif",
        "--sync", "127.0.0.1:30999", "--run-id", RUN_ID, "--max-moves-per-part", "120",
    )  # fmt: skip
    return folder


def test_two_controllers_play_the_parts_in_turn(start: Start, parted_run: Path) -> None:
    run = read_run(parted_run)
    assert all(len(run.parts[s]) > 1 for s in ARMS), run.parts
    port, progress, log = start(
        plan_hash=run.ids.plan_hash,
        windows=run.windows,
        parts={s: len(run.parts[s]) for s in ARMS},
    )
    reported = dict.fromkeys(ARMS, 0)

    def controller(side: Arm, seed: int) -> None:
        rng = random.Random(seed)
        entry = 0
        for n, path in enumerate(run.parts[side], start=1):
            text = path.read_text()
            c = Part.start(port, side, n, entry, plan_hash=run.ids.plan_hash)
            for done, need in calls(text):
                time.sleep(rng.random() * 0.001)
                reported[side] = done
                c.report(done, need)
                wait_for_other(c, need)
            ends = [m for m in map(PART_END.search, text.splitlines()) if m]
            if n < len(run.parts[side]):
                assert len(ends) == 1 and ends[0][1] == side and int(ends[0][2]) == n
                entry = int(ends[0][3])
                c.end(entry)
                time.sleep(rng.random() * 0.05)  # the runner sends the next part
            else:
                assert not ends
                c.bye()

    on_both_arms(controller, timeout_s=120)
    wait_until(lambda: progress.complete)
    assert progress.fault is None
    for side in ARMS:
        assert progress.done[side] == run.windows[side]
    assert sum("may connect" in line for line in log) == sum(len(run.parts[s]) - 1 for s in ARMS)


def test_command_line_log_file(tmp_path: Path) -> None:
    port = free_port()
    write_parts(tmp_path, port, {"left": 1, "right": 1})
    log = tmp_path / "sync.log"
    p = sync_cli("--run", str(tmp_path), "--left", LEFT, "--right", RIGHT, "--log", str(log))
    try:
        play_one_part_each(port)
        _, err = p.communicate(timeout=20)
    finally:
        p.kill()
    assert p.returncode == 0, err
    assert err == ""
    text = log.read_text()
    assert f"listening on 127.0.0.1:{port}" in text
    assert "run complete: left 2, right 2" in text
    assert (
        sync_cli(
            "--run", str(tmp_path), "--left", LEFT, "--right", RIGHT, "--log", str(tmp_path)
        ).wait(20)
        == 2
    )
