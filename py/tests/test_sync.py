"""The handshake coordinator with the real URScript programs: two simulated controllers run
the ``ld_sync`` calls of ``left.script`` and ``right.script`` as URScript would (report,
wait while the other arm is behind), with random delays between them, through
``ldcore.sync`` over TCP. Both must finish, and no arm may pass a sync point before the other
has reported what it needs."""

from __future__ import annotations

import random
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import ldcore
import pytest
from ldcore.sync import ARMS, Progress, parse_line, serve
from support.scenes import astronaut_plan

DEMO_CELL = Path(__file__).resolve().parents[2] / "crates" / "ld-sched" / "cells" / "wide.toml"
SYNC = re.compile(r"^\s*ld_sync\((\d+), (\d+)\)\s*$")


@pytest.fixture(scope="module")
def scripts() -> dict[str, str]:
    plan = astronaut_plan(8, n=40, k=3, seed=2)
    sched = ldcore.schedule(plan, ldcore.Cell.from_file(DEMO_CELL), arms="both")
    return {side: sched.urscript(side, sync="127.0.0.1:30999") for side in ARMS}


def calls(text: str) -> list[tuple[int, int]]:
    return [(int(m[1]), int(m[2])) for m in map(SYNC.match, text.splitlines()) if m]


def test_scripts_name_the_coordinator(scripts: dict[str, str]) -> None:
    for side, text in scripts.items():
        assert 'LD_SYNC_HOST = "127.0.0.1"' in text and "LD_SYNC_PORT = 30999" in text
        assert f'socket_send_line(str_cat("{side} "' in text
        assert "sleep(" not in text, "no open-loop waits"
        c = calls(text)
        assert c, "sync points"
        done = [d for d, _ in c]
        assert done == sorted(done) and len(set(done)) == len(done)
        needs = [n for _, n in c]
        assert max(needs) > 0


def run_controller(
    side: str,
    port: int,
    program: list[tuple[int, int]],
    seed: int,
    log: list[str],
    reported: dict[str, int],
) -> None:
    """What a controller does with its program's ld_sync calls (as the script's ld_sync)."""
    rng = random.Random(seed)
    with socket.create_connection(("127.0.0.1", port), timeout=20) as s:
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        f = s.makefile("rwb")
        other = 0
        for done, need in program:
            time.sleep(rng.random() * 0.002)  # the motion before this point
            reported[side] = done
            if need > other:
                f.write(f"{side} {done} {need}\n".encode())
                f.flush()
                while other < need:
                    reply = f.readline().decode().strip()
                    assert reply.startswith("(") and reply.endswith(")"), reply
                    other = max(other, int(reply[1:-1]))
                # what the other controller itself has sent so far
                theirs = reported[ARMS[1 - ARMS.index(side)]]
                assert theirs >= need, f"{side} passed {done} needing {need}, other sent {theirs}"
                log.append(f"{side} passed {done} with other at {other} >= {need}")
            else:
                f.write(f"{side} {done} 0\n".encode())
                f.flush()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_two_controllers_finish_in_order(scripts: dict[str, str], seed: int) -> None:
    server, progress = serve("127.0.0.1", 0, quiet=True)
    port = server.server_address[1]
    programs = {side: calls(scripts[side]) for side in ARMS}
    log: list[str] = []
    reported = dict.fromkeys(ARMS, 0)
    errors: list[BaseException] = []

    def target(side: str, k: int) -> None:
        try:
            run_controller(side, port, programs[side], seed * 10 + k, log, reported)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=target, args=(s, k)) for k, s in enumerate(ARMS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    server.shutdown()
    server.server_close()
    assert not errors, errors
    assert not any(t.is_alive() for t in threads), "deadlock"
    for side in ARMS:
        assert progress.done[side] == max(d for d, _ in programs[side])
    assert any("passed" in line for line in log), "some arm had to wait"


def test_progress_and_protocol() -> None:
    p = Progress()
    p.report("left", 5)
    p.report("left", 3)  # counts only grow
    assert p.done == {"left": 5, "right": 0}
    assert p.wait_for("right", 5, timeout=0.1) == 5
    assert p.wait_for("left", 1, timeout=0.05) is None
    threading.Timer(0.05, p.report, args=("right", 2)).start()
    assert p.wait_for("left", 2, timeout=5) == 2
    assert parse_line("right 7 0") == ("right", 7, 0)
    assert parse_line("left 3.0 4") == ("left", 3, 4)
    for bad in ("middle 1 2", "left 1", "left -1 2", "left x 2"):
        with pytest.raises(ValueError):
            parse_line(bad)


def test_a_bad_line_is_ignored_and_the_connection_kept() -> None:
    server, progress = serve("127.0.0.1", 0, quiet=True)
    port = server.server_address[1]
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        f = s.makefile("rwb")
        f.write(b"hello\nright 4 0\nleft 1 4\n")
        f.flush()
        assert f.readline().decode().strip() == "(4)"
    server.shutdown()
    server.server_close()
    assert progress.done == {"left": 1, "right": 4}


def test_command_line_refuses_a_port_in_use() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = subprocess.run(
            [sys.executable, "-m", "ldcore.sync", "--host", "127.0.0.1", "--port", str(port)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    assert r.returncode == 2
    assert "cannot listen" in r.stderr and len(r.stderr.strip().splitlines()) == 1
