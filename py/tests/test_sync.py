"""The handshake coordinator ``ldcore.sync`` (protocol 2), through TCP as the programs talk:
only the two controllers' addresses, each fixed to its arm; per part a sync channel (a hello
with this run's id, plan hash, part and entry; reports; its end) and a link channel (beats,
each answered with the other arm's count); the parts connecting in turn; a latched fault
(every beat answered ``(-1)``, nothing passed on again) on anything else; the state file
written before a count is passed on, and a coordinator resumed from it. The controllers are
played from loopback addresses of their own (127.0.0.2 left, 127.0.0.3 right, 127.0.0.4 a
stranger) against a coordinator on 127.0.0.1 (``support.sync_peer``). Also: every event one
log line, a log that blocks never stalls the coordinator. None of these need the native
module; the command line and the real scripts are in test_sync_cli.py."""

from __future__ import annotations

import json
import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from ldcore.sync import (
    ARMS,
    FAULT,
    MAX_COUNT,
    MAX_LINE,
    Arm,
    ArmProgress,
    LogWriter,
    Progress,
    RunIds,
    parse_line,
    read_state,
    serve,
)
from support.sync_peer import (
    CLOSED,
    LEFT,
    PLAN_HASH,
    RIGHT,
    RUN_ID,
    STRANGER,
    Controller,
    Part,
    Start,
    coordinators,
    wait_until,
)


@pytest.fixture
def start() -> Iterator[Start]:
    yield from coordinators()


def arms(port: int) -> dict[str, Part]:
    """Both arms' part 1 connected (hello and link)."""
    return {arm: Part.start(port, arm) for arm in ARMS}


def assert_held(p: Part) -> None:
    """The arm's beats are answered with the fault (soon: another connection's line may
    still be on its way)."""
    assert p.other_reaches(MAX_COUNT) == FAULT


def test_listens_on_loopback_unless_told(start: Start) -> None:
    server, _ = serve(port=0, left=LEFT, right=RIGHT, run_id=RUN_ID, plan_hash=PLAN_HASH)
    try:
        assert server.server_address[0] == "127.0.0.1"
    finally:
        server.shutdown()
        server.server_close()


def test_each_beat_is_answered_with_the_other_arms_count(start: Start) -> None:
    port, progress, log = start()
    c = arms(port)
    assert c["right"].beat() == 0 and c["left"].beat() == 0
    c["right"].report(1, 5)  # right waits for 5 windows of left
    assert c["left"].other_reaches(1) == 1
    c["left"].report(3, 0)
    assert c["right"].other_reaches(3) == 3
    assert c["left"].beat() == 1
    c["left"].report(5, 0)
    assert c["right"].other_reaches(5) == 5
    assert progress.fault is None
    text = "\n".join(log)
    assert "right waits: left at 0 < 5" in text and "right released at left 5" in text


def test_a_third_address_is_refused_unread(start: Start) -> None:
    port, _, log = start()
    stranger = Controller(port, STRANGER)
    stranger.try_send(f"hello left {RUN_ID} {PLAN_HASH} 1 0")
    stranger.try_send("left 1000000000 0")
    assert stranger.answer() == CLOSED
    c = arms(port)
    assert c["right"].beat() == 0, "the stranger's count reached right"
    assert any(f"refused {STRANGER}" in line for line in log), log


def test_an_address_is_fixed_to_its_arm(start: Start) -> None:
    port, progress, _ = start()
    right = Part.start(port, "right")
    impostor = Controller(port, LEFT)
    assert impostor.hello("right") == FAULT
    assert_held(right)
    assert "says hello as 'right'" in (progress.fault or "")


def test_a_third_connection_from_an_arm_latches(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].report(3, 0)
    third = Controller(port, LEFT)
    third.try_send(f"hello left {RUN_ID} {PLAN_HASH} 1 3")
    assert third.answer(timeout=3) in (FAULT, CLOSED)
    assert_held(c["right"])
    assert_held(c["left"])
    assert "a third connection from the left arm's address" in (progress.fault or "")


@pytest.mark.parametrize(
    ("first_line", "reason"),
    [
        (f"hello left 00000000000000000000000000000000 {PLAN_HASH} 1 0", "run id"),
        (f"hello left {RUN_ID} 0000000000000000 1 0", "plan hash"),
        (f"hello left {RUN_ID} {PLAN_HASH} 1 4", "part 1 enters at 4 finished windows, it holds 0"),
        (f"hello left {RUN_ID} {PLAN_HASH} 2 0", "part 2 connected, expected part 1"),
        (f"hello left {RUN_ID} {PLAN_HASH} 1", "expected 'hello left"),
        (f"hello left {RUN_ID} {PLAN_HASH} 1 x", "hello: count 'x'"),
        (f"link left {RUN_ID} 1", "link of part 1 (no hello of that part"),
        ("left 0 0", "expected 'hello left"),
    ],
)
def test_a_wrong_or_missing_hello_latches(start: Start, first_line: str, reason: str) -> None:
    port, progress, _ = start()
    right = Part.start(port, "right")
    left = Controller(port, LEFT)
    left.send(first_line)
    left.send("left 4 0")
    assert_held(right)
    assert reason in (progress.fault or ""), progress.fault


@pytest.mark.parametrize(
    ("channel", "line", "reason"),
    [
        ("sync", "beat", "a beat on the sync channel"),
        ("link", "left 1 0", "on the link channel, which only beats"),
        ("link", f"hello left {RUN_ID} {PLAN_HASH} 1 0", "on the link channel"),
        ("sync", f"link left {RUN_ID} 1", "malformed line"),
    ],
)
def test_each_channel_carries_only_its_own_lines(
    start: Start, channel: str, line: str, reason: str
) -> None:
    port, progress, _ = start()
    c = arms(port)
    conn = c["left"].sync if channel == "sync" else c["left"].link
    assert conn is not None
    conn.send(line)
    assert_held(c["right"])
    assert reason in (progress.fault or ""), progress.fault


def test_a_second_link_latches(start: Start) -> None:
    port, progress, _ = start()
    left = Controller(port, LEFT)
    assert left.hello("left") == 0
    links = [Controller(port, LEFT) for _ in range(2)]
    links[0].send(f"link left {RUN_ID} 1")
    assert links[0].answer() == 0
    links[1].send(f"link left {RUN_ID} 1")
    assert links[1].answer(timeout=3) in (FAULT, CLOSED)
    assert progress.fault is not None and "left" in progress.fault


def test_no_link_after_the_hello_latches(start: Start) -> None:
    port, progress, _ = start(timeout_s=0.3)
    right = Part.start(port, "right")
    left = Controller(port, LEFT)
    assert left.hello("left") == 0
    deadline = time.monotonic() + 3
    while progress.fault is None and time.monotonic() < deadline:
        right.beat()
        time.sleep(0.05)
    assert "left: no link connection within 0.3 s of the hello of part 1" in (progress.fault or "")


@pytest.mark.parametrize(
    "line",
    [
        "left 1e9 0",
        "left 1000000000 0",
        "left 99999999999999999999 0",
        "left inf 0",
        "left nan 0",
        "left 1 1e400",
        "left 2.5 0",
        "left -1 0",
        "left 1 2 3",
        "left x 2",
        "right 1 0",
        "",
        "beat beat",
    ],
)
def test_a_bad_count_or_malformed_line_latches(start: Start, line: str) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].sync.send(line)
    assert c["right"].other_reaches(1) == FAULT
    assert progress.fault is not None
    # the coordinator is still there (and still refuses strangers)
    assert Controller(port, STRANGER).answer() == CLOSED


def test_a_line_that_is_not_ascii_latches(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].sync.send(b"left \xff 0\n")
    wait_until(lambda: progress.fault is not None)
    assert_held(c["right"])
    assert "not ASCII" in (progress.fault or "")


def test_a_fault_is_pushed_to_every_connection_at_once(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].report(2, 0)
    c["left"].sync.send("left 1 0")  # backwards: a restarted program
    for arm in ARMS:
        link = c[arm].link
        assert link is not None
        assert link.answer() == FAULT, f"{arm}'s link thread was not told"
    assert "backwards" in (progress.fault or "")


def test_a_count_going_backwards_latches_for_good(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].report(5, 0)
    assert c["right"].other_reaches(5) == 5
    c["left"].report(2, 0)
    assert c["right"].other_reaches(6) == FAULT
    c["left"].report(6, 0)
    assert_held(c["right"])
    assert "backwards" in (progress.fault or "")


def test_a_disconnect_before_bye_latches(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].report(2, 0)
    c["left"].sync.close()
    assert c["right"].other_reaches(3) == FAULT
    assert "left disconnected before bye" in (progress.fault or "")


def test_a_link_lost_before_the_end_latches_after_the_grace(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    assert c["left"].link is not None
    c["left"].link.close()
    t0 = time.monotonic()
    wait_until(lambda: progress.fault is not None)
    assert time.monotonic() - t0 >= 0.9, "no grace for the part's end line"
    assert "left the link closed (part 1 not at its end)" in (progress.fault or "")


def test_bye_then_disconnect_is_the_end_of_a_run(start: Start) -> None:
    port, progress, log = start()
    c = arms(port)
    c["left"].report(2, 0)
    c["left"].bye()  # the link closes first, then bye: within the grace
    c["right"].report(1, 2)
    assert c["right"].other_reaches(2) == 2
    c["right"].bye()
    wait_until(lambda: progress.complete)
    assert progress.fault is None, progress.fault
    assert any("run complete" in line for line in log), log


def test_silence_on_the_link_latches_and_beats_keep_an_arm_alive(start: Start) -> None:
    port, progress, _ = start(timeout_s=0.4)
    c = arms(port)
    t0 = time.monotonic()
    fault_seen = None
    while time.monotonic() - t0 < 3:
        if c["right"].beat(timeout=0.1) == FAULT:  # right beats; left stays silent
            fault_seen = time.monotonic() - t0
            break
        time.sleep(0.05)
    assert fault_seen is not None, "no fault for a silent arm"
    assert fault_seen < 1.5
    assert "left: no line for 0.4 s (the link connection of part 1)" in (progress.fault or "")


def test_the_sync_channel_may_be_quiet_while_the_link_beats(start: Start) -> None:
    port, progress, _ = start(timeout_s=0.3)
    c = arms(port)
    for _ in range(12):  # 0.6 s without a report: a long move
        for arm in ARMS:
            assert c[arm].beat() == 0
        time.sleep(0.05)
    assert progress.fault is None, progress.fault


def test_an_overlong_line_latches_and_is_not_read_on(start: Start) -> None:
    port, progress, _ = start()
    c = arms(port)
    try:
        c["left"].sync.send(b"left " + b"1" * (100 * MAX_LINE))
    except OSError:
        pass  # the coordinator may close while this is still sending
    assert c["right"].other_reaches(1) == FAULT
    assert "longer than" in (progress.fault or "")


@pytest.mark.parametrize("extra", [0, 1])
def test_a_line_of_max_line_bytes_is_the_longest(start: Start, extra: int) -> None:
    port, progress, _ = start()
    c = arms(port)
    c["left"].sync.send("left 1 0" + " " * (MAX_LINE - 9 + extra))  # MAX_LINE (+ extra) with "\n"
    assert c["right"].other_reaches(1) == (1 if extra == 0 else FAULT)
    assert (progress.fault is None) == (extra == 0), progress.fault


def test_counts_beyond_the_scripts_latch(start: Start) -> None:
    port, progress, _ = start(windows={"left": 3, "right": 4})
    c = arms(port)
    c["left"].report(3, 4)
    c["right"].report(4, 0)
    assert c["left"].other_reaches(4) == 4
    c["left"].report(4, 0)
    assert c["right"].other_reaches(4) == FAULT
    assert "its script has 3" in (progress.fault or "")


# ---- a program in parts: each part connects its pair, in turn ----


def test_a_program_in_parts_reconnects_between_them(start: Start) -> None:
    port, progress, log = start(parts={"left": 3, "right": 1})
    right = Part.start(port, "right")
    left = Part.start(port, "left", 1, 0)
    left.report(2, 0)
    left.end(2)
    right.report(0, 3)  # right waits for a window of left's part 2
    assert right.other_reaches(3, timeout=0.3) == 2
    left = Part.start(port, "left", 2, 2)
    left.report(3, 0)
    assert right.other_reaches(3) == 3
    left.end(3)
    left = Part.start(port, "left", 3, 3)
    left.report(4, 0)
    left.bye()
    right.bye()
    wait_until(lambda: progress.complete)
    assert progress.fault is None
    text = "\n".join(log)
    for event in ("left part 1 ended at 2 windows", "the sync connection of part 1 closed"):
        assert event in text, text
    assert "left hello: run" in text and "part 3, entry 3" in text


def end_part_one(port: int) -> tuple[Part, Part]:
    """Right's part 1 running; left's part 1 of 3 reported 2 windows and ended."""
    right = Part.start(port, "right")
    left = Part.start(port, "left")
    left.report(2, 0)
    left.end(2)
    return left, right


@pytest.mark.parametrize(
    ("after_part_one", "reason"),
    [
        (
            f"hello left {RUN_ID} {PLAN_HASH} 3 2",
            "part 3 connected, expected part 2 (a part skipped",
        ),
        (f"hello left {RUN_ID} {PLAN_HASH} 1 2", "expected part 2 (a part repeated"),
        (f"hello left {RUN_ID} {PLAN_HASH} 2 0", "part 2 enters at 0 finished windows"),
        (f"hello left {RUN_ID} 0000000000000000 2 2", "plan hash"),
        (f"hello left {RUN_ID} {PLAN_HASH} two 2", "left: hello: count 'two'"),
        (f"link left {RUN_ID} 2", "no hello of that part"),
    ],
)
def test_a_part_out_of_turn_latches(start: Start, after_part_one: str, reason: str) -> None:
    port, progress, _ = start(parts={"left": 3, "right": 1})
    _, right = end_part_one(port)
    left = Controller(port, LEFT)
    left.send(after_part_one)
    assert left.answer() == FAULT
    assert_held(right)
    assert reason in (progress.fault or ""), progress.fault


@pytest.mark.parametrize(
    ("lines", "reason"),
    [
        (["left 2 0", "part left 1 5"], "part 1 ends at 5 finished windows, it reported 2"),
        (["left 2 0", "part left 2 2"], "end of part 2 from part 1"),
        (["left 2 0", "part right 1 2"], "expected 'part left <n> <done>', got 'part right"),
        (["left 2 0", "part left 1"], "expected 'part left <n> <done>'"),
        (["left 2 0", "bye"], "bye from part 1 of 3"),
        (["left 2 0", "part left 1 2", "left 3 0"], "line after the end of its part"),
    ],
)
def test_a_wrong_end_of_a_part_latches(start: Start, lines: list[str], reason: str) -> None:
    port, progress, _ = start(parts={"left": 3, "right": 1})
    right = Part.start(port, "right")
    left = Part.start(port, "left")
    for line in lines:
        left.sync.send(line)
    assert right.other_reaches(3) == FAULT
    assert reason in (progress.fault or ""), progress.fault


def test_the_last_part_ends_with_bye_not_part(start: Start) -> None:
    port, progress, _ = start(parts={"left": 2, "right": 1})
    _, right = end_part_one(port)
    left = Part.start(port, "left", 2, 2)
    left.sync.send("part left 2 2")
    assert right.other_reaches(3) == FAULT
    assert "end of part 2 of 2: the last part ends with bye" in (progress.fault or "")


def test_the_next_part_must_connect_within_the_part_timeout(start: Start) -> None:
    port, progress, _ = start(parts={"left": 3, "right": 1}, part_timeout_s=0.3, timeout_s=5)
    _, right = end_part_one(port)
    # the part timeout (0.3 s) latches the fault, not the coordinator's overall timeout (5 s)
    assert right.other_reaches(3, timeout=3) == FAULT
    assert "left: part 2 did not connect within 0.3 s" in (progress.fault or "")


def test_between_parts_a_stranger_is_still_refused(start: Start) -> None:
    port, progress, _ = start(parts={"left": 2, "right": 1})
    _, right = end_part_one(port)
    stranger = Controller(port, STRANGER)
    stranger.try_send(f"hello left {RUN_ID} {PLAN_HASH} 2 2")
    assert stranger.answer() == CLOSED
    left = Part.start(port, "left", 2, 2)
    assert progress.fault is None and left.beat() == 0
    # once part 2 has its pair, a third connection from left's address is a fault again
    third = Controller(port, LEFT)
    third.try_send(f"hello left {RUN_ID} {PLAN_HASH} 3 2")
    assert right.other_reaches(3, timeout=3) == FAULT
    assert "third connection" in (progress.fault or "")


# ---- the state file, and a coordinator resumed from it ----


def saved(path: Path) -> dict[str, dict[str, object]]:
    arms_: dict[str, dict[str, object]] = json.loads(path.read_text())["arms"]
    return arms_


def test_the_state_file_holds_a_count_before_the_other_arm_sees_it(
    start: Start, tmp_path: Path
) -> None:
    state = tmp_path / "sync_state.json"
    port, _, _ = start(state_path=state, parts={"left": 2, "right": 1})
    c = arms(port)
    for k in range(1, 30):
        c["left"].report(k, 0)
        seen = c["right"].other_reaches(k)
        assert isinstance(seen, int) and seen >= k
        # whatever right was told, the file already had
        done = saved(state)["left"]["done"]
        assert isinstance(done, int) and done >= seen
    c["left"].end(29)
    wait_until(lambda: saved(state)["left"]["ended"] is True)
    assert saved(state)["left"] == {"part": 1, "done": 29, "ended": True, "finished": False}
    assert saved(state)["right"] == {"part": 1, "done": 0, "ended": False, "finished": False}


def test_after_a_fault_counts_are_recorded_not_passed_on(start: Start, tmp_path: Path) -> None:
    state = tmp_path / "sync_state.json"
    port, progress, _ = start(state_path=state)
    c = arms(port)
    c["left"].report(4, 0)
    assert c["right"].other_reaches(4) == 4
    c["right"].sync.send("right x 0")  # a fault
    wait_until(lambda: progress.fault is not None)
    c["left"].report(6, 0)  # left finished a window it had been released into
    wait_until(lambda: saved(state)["left"]["done"] == 6)
    assert c["right"].beat() == FAULT
    assert json.loads(state.read_text())["fault"] == progress.fault


def resumed(tmp_path: Path, left: ArmProgress, right: ArmProgress) -> dict[Arm, ArmProgress]:
    """A state file with these arms' progress, as a coordinator writes it, read back."""
    path = tmp_path / "sync_state.json"
    ids = RunIds(RUN_ID, PLAN_HASH)
    progress = Progress(ids=ids, state_path=path, resume={"left": left, "right": right})
    assert progress.fault is None
    return read_state(path, ids)


def test_a_resumed_coordinator_starts_from_the_state(start: Start, tmp_path: Path) -> None:
    resume = resumed(tmp_path, ArmProgress(2, 17), ArmProgress(1, 9, ended=True))
    port, progress, _ = start(resume=resume, parts={"left": 3, "right": 2})
    left = Part.start(port, "left", 2, 17)  # the resume program of left's part 2
    right = Part.start(port, "right", 2, 9)  # right's part 1 had ended: its part 2
    assert left.beat() == 9 and right.beat() == 17
    right.report(10, 18)
    left.report(18, 0)
    assert right.other_reaches(18) == 18
    assert progress.fault is None


@pytest.mark.parametrize(
    ("hello", "reason"),
    [
        ((2, 16), "part 2 enters at 16 finished windows, it holds 17"),
        ((1, 0), "part 1 connected, expected part 2"),
        ((3, 17), "part 3 connected, expected part 2"),
    ],
)
def test_a_resume_at_another_count_is_refused(
    start: Start, tmp_path: Path, hello: tuple[int, int], reason: str
) -> None:
    resume = resumed(tmp_path, ArmProgress(2, 17), ArmProgress(1, 3))
    port, progress, _ = start(resume=resume)
    left = Controller(port, LEFT)
    assert left.hello("left", *hello) == FAULT
    assert reason in (progress.fault or ""), progress.fault


def test_a_finished_arm_may_not_connect_again_after_a_resume(start: Start, tmp_path: Path) -> None:
    resume = resumed(tmp_path, ArmProgress(3, 40, finished=True), ArmProgress(1, 3))
    port, progress, _ = start(resume=resume)
    assert Controller(port, LEFT).hello("left", 3, 40) == FAULT
    assert "left: hello of part 3 after bye" in (progress.fault or "")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s.update(run_id="0" * 32), "the state of run"),
        (lambda s: s.update(format="x"), "not a coordinator's state file"),
        (lambda s: s["arms"]["left"].update(done=-1), "left: expected part, done"),
        (lambda s: s["arms"]["right"].pop("ended"), "right: expected part, done"),
    ],
)
def test_a_state_file_of_another_run_or_malformed_is_refused(
    tmp_path: Path, edit: object, message: str
) -> None:
    resumed(tmp_path, ArmProgress(2, 17), ArmProgress(1, 3))
    path = tmp_path / "sync_state.json"
    s = json.loads(path.read_text())
    edit(s)  # type: ignore[operator]
    path.write_text(json.dumps(s))
    with pytest.raises(ValueError, match=message):
        read_state(path, RunIds(RUN_ID, PLAN_HASH))


# ---- the log ----


def test_every_event_is_one_log_line(start: Start) -> None:
    port, _, log = start()
    Controller(port, STRANGER).answer()
    c = arms(port)
    c["right"].report(1, 2)
    wait_until(lambda: any("right waits" in line for line in log))
    c["left"].report(2, 0)
    assert c["right"].other_reaches(2) == 2
    c["left"].report(1, 0)
    assert c["right"].other_reaches(3) == FAULT
    text = "\n".join(log)
    for event in (
        f"refused {STRANGER}",
        f"left connected from {LEFT}",
        f"right hello: run {RUN_ID}, plan {PLAN_HASH}, part 1, entry 0",
        "right link: part 1",
        "right done 1 need 2",
        "right waits: left at 0 < 2",
        "left done 2 need 0",
        "right released at left 2",
        "FAULT: left reports 1 finished windows after 2",
    ):
        assert event in text, f"{event!r} not logged:\n{text}"
    assert all("\n" not in line for line in log)


def test_protocol_lines() -> None:
    assert parse_line("right 7 0") == ("right", 7, 0)
    assert parse_line("left 3.0 4") == ("left", 3, 4)
    for bad in ("middle 1 2", "left 1", "left -1 2", "left x 2", "left inf 1", "left 1e3 1"):
        with pytest.raises(ValueError):
            parse_line(bad)


class BlockingStream:
    """A stream whose writes block until released (a full pipe, a stopped terminal)."""

    def __init__(self) -> None:
        self.release = threading.Event()
        self.lines: list[str] = []

    def write(self, text: str) -> int:
        self.release.wait()
        self.lines.append(text)
        return len(text)

    def flush(self) -> None:
        self.release.wait()


def test_a_blocked_log_never_stalls_the_coordinator() -> None:
    stream = BlockingStream()
    writer = LogWriter(stream, max_lines=5)  # type: ignore[arg-type]
    progress = Progress(log=writer)
    # every report logs under the state lock; with the log blocked they all go through
    worker = threading.Thread(
        target=lambda: [progress.report(arm, k) for k in range(1, 50) for arm in ARMS]
    )
    worker.start()
    worker.join(timeout=5)
    assert not worker.is_alive(), "the coordinator waited for its log"
    assert progress.done == {"left": 49, "right": 49}
    assert stream.lines == []
    # once the stream takes lines again they are written, with a count of those dropped
    stream.release.set()
    writer.close()
    text = "".join(stream.lines)
    assert "left done 1 need 0" in text
    assert re.search(r"\(\d+ log lines dropped: the log blocked\)", text), text
    progress.report("left", 50)
    # after close nothing is written and nothing waits
    assert "left done 50" not in "".join(stream.lines)
