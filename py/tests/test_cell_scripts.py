"""The scripts route, ``python -m ldcore.cell scripts``, end to end against fake controllers
(``support.fake_ur``): each arm's parts of real runs (``ld-cli run``, several parts each) are
sent to a fake's script port and run by the fake's URScript interpreter — the program's own
text: its hello and link, its beats and watchdog, its position check, its ``ld_sync``
calls — against the runner's coordinator, with moves at random real speeds; the runner
follows them through the fakes' Dashboard servers. Nothing here has run on URSim or a
controller."""

from __future__ import annotations

import argparse
import json
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from ldcore.cell import Payload
from ldcore.cell import scripts as runner
from ldcore.cell.program import load_run
from ldcore.errors import RunnerError
from ldcore.sync import ARMS, STATE_FORMAT, read_run
from support.cli import run_cli_ok
from support.fake_ur import FakeArm, Faults, fake_pair
from support.scenes import write_astronaut_npz

RUN_ID = "5f0c6e2a9b1d4e7f8a3c2b1d0e9f8a7b"
LEFT, RIGHT = "127.0.0.2", "127.0.0.3"
SCALE = 200.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def make_run(folder: Path, n: int, max_moves: int) -> Path:
    """A run folder of ``n`` strokes whose scripts reach a coordinator on 127.0.0.1 at a
    port free now, in parts of at most ``max_moves`` moves."""
    scene = write_astronaut_npz(folder / "scene.npz", 8)
    run = folder / "run"
    run_cli_ok(
        "run", "--scene", str(scene), "-n", str(n), "-k", "3", "-o", str(run), "--no-gif",
        "--sync", f"127.0.0.1:{free_port()}", "--run-id", RUN_ID,
        "--max-moves-per-part", str(max_moves),
    )  # fmt: skip
    return run


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_run(tmp_path_factory.mktemp("small"), 40, 150)


def start_q(run: Path, arm: str) -> list[float]:
    m = json.loads((run / "scripts" / "scripts.json").read_text())
    return list(m[arm]["parts"][0]["start_q"])


@pytest.fixture
def fakes(small_run: Path) -> Iterator[tuple[dict[str, FakeArm], int, int]]:
    """Both fakes, each arm standing where its part 1 starts; the run folder without the
    state file of a test before."""
    (small_run / "sync_state.json").unlink(missing_ok=True)
    arms, script, dash = fake_pair(scale=SCALE, seed=1)
    for arm in ARMS:
        arms[arm].q = start_q(small_run, arm)
    yield arms, script, dash
    for a in arms.values():
        a.close()


def cli_args(run: Path, script: int, dash: int, *extra: str) -> argparse.Namespace:
    ap = argparse.ArgumentParser()
    runner.add_arguments(ap)
    return ap.parse_args(
        [
            str(run), "--left", LEFT, "--right", RIGHT, "--script-port", str(script),
            "--dashboard-port", str(dash), "--poll", "0.01", *extra,
        ]
    )  # fmt: skip


def outcomes(arm: FakeArm) -> list[str]:
    return [p.outcome or "running" for p in arm.programs]


def test_the_parts_run_end_to_end_through_the_script_port(
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
) -> None:
    arms, script, dash = fakes
    run = read_run(small_run)
    assert all(len(run.parts[a]) > 2 for a in ARMS), "several parts each"
    log: list[str] = []
    code = runner.main(cli_args(small_run, script, dash), log=log.append)
    out = capsys.readouterr()
    assert code == 0, (out.err, log[-20:], {a: arms[a].popups for a in ARMS})
    for a in ARMS:
        assert [p.name for p in arms[a].programs] == [
            f"{a}_drawing_{k:03}" for k in range(1, len(run.parts[a]) + 1)
        ]
        assert outcomes(arms[a]) == ["ended"] * len(run.parts[a]), (a, arms[a].popups)
        assert arms[a].popups == [] and arms[a].compile_errors == []
        # each thread its own socket: the main program "ld", the link thread "ld_link"
        assert [p.shared_sockets for p in arms[a].programs] == [[]] * len(run.parts[a]), a
    state = json.loads((small_run / "sync_state.json").read_text())
    assert state["complete"] is True, (state, log[-10:])
    assert {a: state["arms"][a]["done"] for a in ARMS} == run.windows
    # one payload rule: the scripts end with the payload the executor's programs end with
    executor = load_run(small_run)
    for a in ARMS:
        last = [s for s in executor[a].steps if isinstance(s, Payload)][-1]
        mass, cog = arms[a].payload
        assert cog is not None and cog != [0.0, 0.0, 0.0], a
        assert mass == pytest.approx(last.mass_kg, abs=5e-4), a
        assert cog == pytest.approx(list(last.cog_m), abs=5e-5), a


def test_a_part_that_starts_away_from_its_joints_halts_and_stops_both(
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
) -> None:
    arms, script, dash = fakes
    arms["left"].jog([0, 0.02, 0, 0, 0, 0])  # the arm is not where part 1 starts
    log: list[str] = []
    assert runner.main(cli_args(small_run, script, dash), log=log.append) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("stopped: coordinator fault: left disconnected before bye (part 1")
    assert err.endswith("both arms stopped")
    (popup,) = arms["left"].popups
    assert re.fullmatch(
        r"layered-depth: left part 1: joint 2 \(shoulder\) is 0\.02\d* rad from where the part "
        r"starts: jog the arm there, then start the part again",
        popup,
    ), popup
    assert outcomes(arms["left"]) == ["halted"]
    assert arms["left"].segments == [], "the arm moved"
    assert "stop" in [line.split(": ")[1] for line in log if line.startswith("left: stop")]


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda a: setattr(a, "remote", False), "right: not in remote control ('false')"),
        (lambda a: setattr(a, "version", (5, 5, 0, 0)), "right: PolyScope 'URSoftware 5.5.0.0"),
        (
            lambda a: setattr(a, "safety", "PROTECTIVE_STOP"),
            "right: 'Safetystatus: PROTECTIVE_STOP'",
        ),
        (lambda a: setattr(a, "mode", "IDLE"), "right: 'Robotmode: IDLE', not RUNNING"),
    ],
)
def test_an_arm_not_ready_is_refused_before_anything_is_sent(
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
    setup: object,
    message: str,
) -> None:
    arms, script, dash = fakes
    setup(arms["right"])  # type: ignore[operator]
    assert runner.main(cli_args(small_run, script, dash), log=lambda _m: None) == 1
    err = capsys.readouterr().err
    assert message in err, err
    assert arms["left"].programs == [] and arms["right"].programs == []


def test_before_polyscope_5_6_is_in_remote_control_is_named(small_run: Path) -> None:
    arms, script, dash = fake_pair()
    try:
        arms["left"].version = (5, 4, 3, 0)
        d = runner.Dashboard(LEFT, dash)
        assert d.ask("is in remote control") == "could not understand: 'is in remote control'"
        with pytest.raises(runner.RunnerError, match=r"needs 5\.6 or later"):
            runner.check_ready("left", d)
        d.close()
    finally:
        for a in arms.values():
            a.close()


def test_a_protective_stop_stops_both_arms_with_one_line(
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
) -> None:
    arms, script, dash = fakes
    arms["right"].faults = Faults(protective_stop_at=150)
    assert runner.main(cli_args(small_run, script, dash), log=lambda _m: None) == 1
    err = capsys.readouterr().err.strip()
    assert re.fullmatch(
        r"stopped: right part \d+ of \d+ \(right\.\d{3}\.script\): Safetystatus: PROTECTIVE_STOP "
        r"\(program PAUSED right_drawing_\d{3}\); both arms stopped",
        err,
    ), err
    for a in ARMS:
        assert not arms[a].playing, f"{a} still runs"
    stopped = [s for s in arms["right"].segments if not s.completed]
    assert len(stopped) == 1, "the stopped arm stands in the middle of a move"


class _Answers:
    """A Dashboard server that answers in turn what it is given (``stop``: ``Stopped``)."""

    def __init__(self, *answers: str) -> None:
        self.answers = list(answers)
        self.asked: list[str] = []

    def ask(self, command: str) -> str:
        self.asked.append(command)
        return "Stopped" if command == "stop" else self.answers.pop(0)


class _Open:
    """A secondary interface that stays open."""

    closed: str | None = None


def polled(left: _Answers) -> tuple[str, list[str]]:
    """The runner's failure after one poll of the left arm's Dashboard ``left``, and what
    the right arm's was asked."""
    right = _Answers()
    r = runner.Runner(
        {a: [] for a in ARMS},
        {"left": left, "right": right},  # type: ignore[dict-item]
        {a: _Open() for a in ARMS},  # type: ignore[misc]
        None,
        log=lambda _m: None,
    )
    with pytest.raises(RunnerError) as e:
        r.poll("left")
    return str(e.value), right.asked


def test_a_stop_between_the_dashboard_questions_is_named() -> None:
    # the safety status is read NORMAL, then the protective stop pauses the program before
    # its state is read: asked again, the message names the stop
    normal, running = "Safetystatus: NORMAL", "Robotmode: RUNNING"
    paused = "PAUSED left_drawing_001"
    err, right = polled(_Answers(normal, running, paused, "Safetystatus: PROTECTIVE_STOP", running))
    assert err == (
        "left (between programs): Safetystatus: PROTECTIVE_STOP (program PAUSED "
        "left_drawing_001); both arms stopped"
    ), err
    assert right == ["stop"], "both arms stopped"
    # a pause with the safety status still normal is named as a program state
    err, _ = polled(_Answers(normal, running, paused, normal, running))
    assert err == (
        "left (between programs): program state 'PAUSED left_drawing_001'; both arms stopped"
    ), err


def test_a_part_that_does_not_compile_never_says_hello(
    tmp_path: Path,
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
) -> None:
    arms, script, dash = fakes
    # a controller that does not know a function the part calls: it does not start
    import shutil

    from ldcore.sync import fnv1a64

    run = tmp_path / "run"
    shutil.copytree(small_run, run)
    part = run / "scripts" / "left.001.script"
    text = part.read_text().replace("get_actual_joint_positions()", "get_actual_joint_position()")
    part.write_text(text)
    manifest = json.loads((run / "scripts" / "scripts.json").read_text())
    entry = manifest["left"]["parts"][0]
    entry["bytes"], entry["fnv1a64"] = len(text.encode()), fnv1a64(text.encode())
    (run / "scripts" / "scripts.json").write_text(json.dumps(manifest))
    args = cli_args(run, script, dash, "--start-timeout", "1")
    assert runner.main(args, log=lambda _m: None) == 1
    err = capsys.readouterr().err
    assert "left part 1 of" in err and "no hello within 1 s" in err, err
    (e,) = arms["left"].compile_errors
    assert "compile_error_name_not_found:get_actual_joint_position:" in e


SYNC_PY = Path(__file__).resolve().parents[1] / "python" / "ldcore" / "sync.py"


def wait_until(cond: object, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():  # type: ignore[operator]
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


@pytest.mark.parametrize("how", ["killed", "frozen"])
def test_a_lost_coordinator_halts_both_programs_by_their_watchdog(
    tmp_path: Path, small_run: Path, fakes: tuple[dict[str, FakeArm], int, int], how: str
) -> None:
    # the coordinator as its own process, both arms' part 1 sent to their script ports, then
    # the coordinator killed (its connections closed) or frozen (SIGSTOP: nothing answers)
    arms, script, dash = fakes
    for a in ARMS:
        arms[a].scale = 2.0  # part 1 lasts seconds: the watchdog halts it in the middle
    run = read_run(small_run)
    proc = subprocess.Popen(
        [sys.executable, str(SYNC_PY), "--run", str(small_run), "--left", LEFT, "--right", RIGHT,
         "--state", str(tmp_path / "state.json")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    sec = {}
    try:
        wait_until(lambda: listening(run.port))
        sec = {a: runner.Secondary(ip, script) for a, ip in (("left", LEFT), ("right", RIGHT))}
        for a in ARMS:
            sec[a].send_program(run.parts[a][0].read_text())
        wait_until(lambda: all(len(arms[a].segments) > 5 for a in ARMS))
        assert all(arms[a].playing for a in ARMS), {a: arms[a].popups for a in ARMS}
        lost = time.monotonic()
        proc.send_signal(signal.SIGKILL if how == "killed" else signal.SIGSTOP)
        wait_until(lambda: not any(arms[a].playing for a in ARMS), timeout=10)
        for a in ARMS:
            (prog,) = arms[a].programs
            assert prog.outcome == "halted", (a, prog.outcome)
            (popup,) = arms[a].popups
            assert "handshake coordinator" in popup, popup
            if how == "frozen":
                assert popup == "layered-depth: no answer from the handshake coordinator for 2 s"
            # the programs' own watchdog halted them, before their part's end
            assert prog.ended_at is not None and prog.ended_at > lost, a
    finally:
        for s in sec.values():
            s.close()
        proc.send_signal(signal.SIGCONT)
        proc.kill()
        proc.wait(10)


def listening(port: int) -> bool:
    try:
        socket.create_connection(
            ("127.0.0.1", port), timeout=1, source_address=("127.0.0.5", 0)
        ).close()
        return True
    except OSError:
        return False


def test_a_200_stroke_run_runs_end_to_end_in_parts(
    tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = make_run(tmp_path_factory.mktemp("big"), 200, 400)
    run = read_run(folder)
    assert all(len(run.parts[a]) >= 8 for a in ARMS), {a: len(run.parts[a]) for a in ARMS}
    arms, script, dash = fake_pair(scale=2 * SCALE, seed=7)
    try:
        for a in ARMS:
            arms[a].q = start_q(folder, a)
        log: list[str] = []
        code = runner.main(cli_args(folder, script, dash), log=log.append)
        assert code == 0, (capsys.readouterr().err, log[-10:])
        for a in ARMS:
            assert outcomes(arms[a]) == ["ended"] * len(run.parts[a]), (a, arms[a].popups)
            moves = sum(1 for s in arms[a].segments if s.completed)
            manifest = json.loads((folder / "scripts" / "scripts.json").read_text())
            assert moves == sum(p["moves"] for p in manifest[a]["parts"]), a
        assert sum("waits:" in line for line in log) > 0, "the arms never waited for each other"
        state = json.loads((folder / "sync_state.json").read_text())
        assert state["complete"] is True
        assert {a: state["arms"][a]["done"] for a in ARMS} == run.windows
    finally:
        for f in arms.values():
            f.close()


@pytest.mark.parametrize(
    ("spoil", "message"),
    [
        (lambda d: (d / "left.002.script").unlink(), "cannot read"),
        (lambda d: (d / "right.001.script").write_text("def right():\nend\n"), "size or hash"),
        (
            lambda d: (d / "scripts.json").write_text(
                (d / "scripts.json").read_text().replace('"part": 2', '"part": 5')
            ),
            "part 2 is missing",
        ),
        (lambda d: (d / "scripts.json").unlink(), "no scripts.json"),
    ],
)
def test_a_bad_manifest_is_refused_before_anything_is_sent(
    tmp_path: Path,
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
    spoil: object,
    message: str,
) -> None:
    import shutil

    arms, script, dash = fakes
    run = tmp_path / "run"
    shutil.copytree(small_run, run)
    spoil(run / "scripts")  # type: ignore[operator]
    assert runner.main(cli_args(run, script, dash), log=lambda _m: None) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    for a in ARMS:
        assert arms[a].programs == [] and arms[a].compile_errors == [], a


class BlockingStderr:
    """A stderr that takes text but blocks on flush until released (a stopped terminal)."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.text: list[str] = []

    def write(self, text: str) -> int:
        self.text.append(text)
        return len(text)

    def flush(self) -> None:
        self.release.wait()

    def isatty(self) -> bool:
        return False


def test_a_blocked_stderr_never_holds_up_the_run(
    small_run: Path, fakes: tuple[dict[str, FakeArm], int, int], monkeypatch: pytest.MonkeyPatch
) -> None:
    arms, script, dash = fakes
    run = read_run(small_run)
    stderr = BlockingStderr()
    monkeypatch.setattr("sys.stderr", stderr)
    result: list[int] = []
    args = cli_args(small_run, script, dash)
    main = threading.Thread(target=lambda: result.append(runner.main(args)), daemon=True)
    main.start()
    # every part runs while stderr is blocked: the log (default: a LogWriter) waits
    wait_until(lambda: all(len(arms[a].programs) == len(run.parts[a]) for a in ARMS), 60)
    stderr.release.set()
    main.join(timeout=60)
    assert result == [0]
    assert any("ldcore.sync" in t for t in stderr.text), "the log reached stderr in the end"


def resume_state(run: Path, arms: dict[str, tuple[int, int, bool]]) -> None:
    """A coordinator's state file of ``run`` that stopped with each arm at (part, done,
    ended)."""
    ids = read_run(run).ids
    state = {
        "format": STATE_FORMAT,
        "run_id": ids.run_id,
        "plan_hash": ids.plan_hash,
        "arms": {
            a: {"part": p, "done": d, "ended": e, "finished": False}
            for a, (p, d, e) in arms.items()
        },
        "fault": "right: protective stop (test)",
        "complete": False,
    }
    (run / "sync_state.json").write_text(json.dumps(state))


def test_a_resume_after_a_part_ended_goes_on_with_the_next_part(
    small_run: Path,
    fakes: tuple[dict[str, FakeArm], int, int],
    capsys: pytest.CaptureFixture[str],
) -> None:
    arms, script, dash = fakes
    run = read_run(small_run)
    manifest = json.loads((small_run / "scripts" / "scripts.json").read_text())
    second = {a: manifest[a]["parts"][1] for a in ARMS}
    resume_state(small_run, {a: (1, int(second[a]["entry"]), True) for a in ARMS})
    for a in ARMS:  # both arms stand where part 1 ended, where part 2 starts
        arms[a].q = list(second[a]["start_q"])
    log: list[str] = []
    code = runner.main(cli_args(small_run, script, dash, "--resume"), log=log.append)
    assert code == 0, (capsys.readouterr().err, log[-20:], {a: arms[a].popups for a in ARMS})
    for a in ARMS:
        assert [p.name for p in arms[a].programs] == [
            f"{a}_drawing_{k:03}" for k in range(2, len(run.parts[a]) + 1)
        ], "part 1 is not sent again"
        assert outcomes(arms[a]) == ["ended"] * (len(run.parts[a]) - 1), (a, arms[a].popups)
    state = json.loads((small_run / "sync_state.json").read_text())
    assert state["complete"] is True
    assert {a: state["arms"][a]["done"] for a in ARMS} == run.windows
