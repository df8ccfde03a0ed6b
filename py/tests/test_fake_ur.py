"""The fake controllers the scripts route is tested against (``support.fake_ur``) hold to what
UR documents: the URScript interpreter's semantics (``to_str``'s six decimals,
``socket_read_ascii_float``'s ``[0, nan]`` on a failed read or a time-out, threads and
globals, a socket used by a thread that did not open it noted, ``halt``, a program that
calls an unknown function not compiling), the script port
(a program replaces the running one; the state stream the runner reads joints from) and the
Dashboard server's replies."""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Iterator

import pytest
from ldcore.cell import scripts as runner
from support.fake_ur import FakeArm, fake_pair, trapezoid_s
from support.urscript import CompileError, Program, parse, to_str


@pytest.fixture
def arm() -> Iterator[FakeArm]:
    a = FakeArm("left", "127.0.0.2", scale=100.0)
    yield a
    a.close()


def run(arm: FakeArm, body: str, timeout: float = 10.0) -> Program:
    """``body`` (lines indented by two) as a program, run to its end on ``arm``."""
    prog = Program("def t():\n" + body + "end\n", arm)
    arm.program = prog
    prog.start()
    prog.join(timeout)
    assert prog.outcome is not None, "still running"
    return prog


def test_to_str_writes_floats_with_six_decimals() -> None:
    assert to_str(3) == "3" and to_str(3.0) == "3.000000" and to_str(True) == "True"
    assert to_str([1, 2.5]) == "[1, 2.500000]"


def test_blocks_globals_and_threads(arm: FakeArm) -> None:
    prog = run(
        arm,
        """  global n = 0
  x = 5
  def bump(k):
    n = n + k
    return n
  end
  thread count():
    while True:
      n = n + 1
      sync()
    end
  end
  if x < 3:
    textmsg("small")
  elif x == 5:
    textmsg(str_cat("five ", to_str(bump(10))))
  else:
    textmsg("big")
  end
  h = run count()
  while n < 20:
    sync()
  end
  kill h
  local m = n
  sleep(0.01)
  textmsg(to_str(n == m))
""",
    )
    assert prog.outcome == "ended", prog.outcome
    assert arm.messages == ["five 10", "True"], "kill did not stop the thread"


def test_halt_stops_the_program_and_its_threads(arm: FakeArm) -> None:
    prog = run(
        arm,
        """  thread spin():
    while True:
      sync()
    end
  end
  h = run spin()
  popup("stopping", title="t", error=True)
  halt
  textmsg("after halt")
""",
    )
    assert prog.outcome == "halted" and arm.popups == ["stopping"] and arm.messages == []


def test_a_read_that_fails_or_times_out_gives_zero_and_nan(arm: FakeArm) -> None:
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen()
        port = srv.getsockname()[1]
        peer: list[socket.socket] = []
        threading.Thread(target=lambda: peer.append(srv.accept()[0]), daemon=True).start()
        prog = run(
            arm,
            f"""  ok = socket_open("127.0.0.1", {port}, "s")
  r = socket_read_ascii_float(1, "s", 0.2)
  textmsg(str_cat(to_str(ok), str_cat(" ", str_cat(to_str(r[0]), str_cat(" ", to_str(r[1]))))))
  textmsg(to_str(socket_send_line("x", "nope")))
""",
        )
    assert prog.outcome == "ended", prog.outcome
    assert arm.messages == ["True 0.000000 nan", "False"]


def test_a_socket_used_by_a_thread_that_did_not_open_it_is_noted(arm: FakeArm) -> None:
    with socket.socket() as srv:
        srv.bind(("127.0.0.1", 0))
        srv.listen()
        port = srv.getsockname()[1]
        peers: list[socket.socket] = []

        def accept() -> None:
            for _ in range(3):
                peers.append(srv.accept()[0])

        threading.Thread(target=accept, daemon=True).start()
        prog = run(
            arm,
            f"""  global sent = False
  socket_open("127.0.0.1", {port}, "own")
  socket_open("127.0.0.1", {port}, "shared")
  thread other():
    socket_open("127.0.0.1", {port}, "mine")
    socket_send_line("a", "mine")
    socket_send_line("b", "shared")
    sent = True
  end
  h = run other()
  while not sent:
    sync()
  end
  socket_send_line("c", "own")
""",
        )
        for p in peers:
            p.close()
    assert prog.outcome == "ended", prog.outcome
    assert prog.shared_sockets == ["shared"]


def test_a_program_that_calls_an_unknown_function_does_not_compile(arm: FakeArm) -> None:
    with pytest.raises(CompileError, match="compile_error_name_not_found:no_such_function:"):
        Program("def t():\n  no_such_function(1)\nend\n", arm)
    with pytest.raises(CompileError, match="column 1"):
        parse("  def t():\n  sync()\nend\n")


def test_the_script_port_replaces_a_running_program_and_streams_joints() -> None:
    arms, script, dash = fake_pair(scale=100.0)
    try:
        left = arms["left"]
        left.q = [0.1, -1.2, 1.3, -1.4, -1.5, 0.6]
        sec = runner.Secondary("127.0.0.2", script)
        assert sec.joints() == pytest.approx(left.q)
        sec.send_program("def a():\n  while True:\n    sync()\n  end\nend\n")
        deadline = time.monotonic() + 5
        while not left.playing and time.monotonic() < deadline:
            time.sleep(0.01)
        first = left.program
        sec.send_program('def b():\n  textmsg("b")\nend\n')
        while left.messages != ["b"] and time.monotonic() < deadline:
            time.sleep(0.01)
        assert first is not None and first.outcome == "stopped"
        assert [p.name for p in left.programs] == ["a", "b"]
        d = runner.Dashboard("127.0.0.2", dash)
        assert d.greeting == "Connected: Universal Robots Dashboard Server"
        assert d.ask("programState") == "STOPPED b"
        assert d.ask("get robot model") == "UR5"
        assert d.ask("PolyscopeVersion").startswith("URSoftware 5.15.0.0 (")
        assert d.ask("stop") == "Stopped"
        d.close()
        sec.close()
    finally:
        for a in arms.values():
            a.close()


def test_a_move_takes_its_trapezoid_time() -> None:
    assert trapezoid_s(1.0, 1.0, 1.0) == pytest.approx(2.0)
    assert trapezoid_s(1.0, 1.0, 1.0, from_rest=False, to_rest=False) == pytest.approx(1.0)
    assert trapezoid_s(0.25, 1.0, 1.0) == pytest.approx(2 * math.sqrt(0.25))
