"""Handshake coordinator for the two arms' URScript programs: ``python -m ldcore.sync``.

``ld-cli run`` writes each arm's URScript program in parts (``scripts/left.001.script``, ...,
listed in order with sizes and hashes in ``scripts/scripts.json``) so that on a real cell the
two controllers keep the verified order whatever their real speeds. Each part talks to this
coordinator in ASCII lines of at most ``MAX_LINE`` bytes, answered ``(<n>)`` (what URScript's
``socket_read_ascii_float`` reads), over two connections from its controller's address
(protocol 2):

The **sync channel** (the main thread's socket ``"ld"``):
  ``hello <arm> <run id> <plan hash> <part> <entry>``, answered ``(0)`` if arm, run id and
  plan hash are this run's (``LD_RUN_ID``, ``LD_PLAN_HASH``), ``part`` (1-based) is the one
  the arm runs next and ``entry`` (the count of finished windows the program starts from: 0
  for part 1, the count the part before ended at, or a resume's window) the count held for
  the arm; refused ``(-1)`` otherwise. Then ``<arm> <done> <need>`` at each sync point
  (``ld_sync``: ``done`` windows finished; the arm goes on once the other has finished
  ``need``), not answered; at the end ``part <arm> <n> <done>`` (part ``n`` ended at ``done``,
  the count reported; the next part may connect within ``--part-timeout`` s) or, from the
  last part, ``bye``.
The **link channel** (the ``ld_link`` thread's own socket ``"ld_link"``, after the hello):
  ``link <arm> <run id> <part>``, answered ``(0)``; then ``beat`` every 0.5 s, **each**
  answered ``(<n>)``: the other arm's count of finished windows, or ``-1`` once a fault has
  latched. The thread keeps the program's ``ld_other`` and ``ld_fault`` from these; with no
  answer for 2 s it stops the program (popup, halt), so a lost coordinator stops both arms.

Each arm's address may open exactly one sync and one link connection per part, the next
part's pair after the part before has ended. Everything else is a **latched fault**: another
address's line, a third connection, a wrong hello or link line (arm, run id, plan hash, a part
skipped, repeated or after ``bye``, an entry other than the count held), a beat on the sync
or a report on the link channel, a malformed or over-long line, a count that is not a whole
number in ``0..=MAX_COUNT`` (``inf``, ``nan``, ``1e9``), going backwards or above the arm's
script (``--run``), no beat for ``--timeout`` s (a paused or dead program), no link within
``--timeout`` of the hello, a connection lost before its part's end (a link closing first
has ``RECONNECT_GRACE_S`` for the end line), a part ending at another count than reported,
``bye`` before the last part, the next part late. A fault holds both arms for the rest of the
run: every connection is sent ``(-1)`` at once, every beat answered ``(-1)``, no count passed
on again, until the coordinator is stopped; reports that still come are recorded in the state
file only (where each arm stands). Other addresses are closed unread.

The **state file** (``--state FILE``; with ``--run DIR`` by default ``sync_state.json`` in the
run folder) is written atomically (temporary file, synced, renamed) after every hello, report,
part end and bye, *before* a count is passed on, so it never holds less than the other arm
may have acted on: per arm the part running or last ended, ``ended``, ``finished`` (``bye``)
and ``done`` (finished windows). ``--resume STATE`` starts from such a file of this run:
counts start there, and each arm is expected with the part it was in, entering at its count
(a resume program), or the next part if that one had ended. A fresh start never overwrites
the state of an unfinished run (give ``--resume`` or remove the file).

Run it on a PC both controllers reach, before the programs (``python -m ldcore.cell scripts``
runs one itself): ``python3 py/python/ldcore/sync.py --run run/ --left IP --right IP``.
``--run`` reads run id, plan hash, address and port (``ld-cli run --sync HOST:PORT``), each
arm's windows and parts from ``scripts.json`` and the parts it lists (in ``DIR`` or
``DIR/scripts``); else give ``--run-id``, ``--plan-hash`` and ``--host`` (default 127.0.0.1).
Every event is one log line on stderr (``--log FILE``: there), written by a thread of its own
(:class:`LogWriter`), so a log that blocks never stalls the coordinator, which logs under its
state lock. Standard library only (any Python >= 3.10).
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import queue
import re
import socket
import socketserver
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Literal, TextIO

Arm = Literal["left", "right"]
"""An arm, as every file and line of a run names it."""
ARMS: tuple[Arm, Arm] = ("left", "right")
"""Both arms, left first (the order of every per-arm listing)."""
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 30100
DEFAULT_TIMEOUT_S = 5.0
DEFAULT_PART_TIMEOUT_S = 120.0  # for an arm's next part to connect after the one before ended
MANIFEST = "scripts.json"
STATE_FILE = "sync_state.json"  # the state file's name in the run folder
STATE_FORMAT = "layered-depth sync state 1"
RECONNECT_GRACE_S = 1.0
"""How long a connection's end waits for its part's end line (a link closing just before
the sync channel's ``part`` line, a part's next connection just after it)."""
MAX_LINE = 200  # the longest line accepted, in bytes with its newline
MAX_COUNT = 10_000_000
"""Largest count of windows accepted (2000 strokes make about 14 000 windows per arm)."""
FAULT = -1  # the answer to every beat (and to a refused hello) once the run has faulted

Log = Callable[[str], None]
IpAddress = ipaddress.IPv4Address | ipaddress.IPv6Address
Role = Literal["sync", "link"]

_COUNT = re.compile(r"\d{1,8}(\.0{1,6})?")
_TOKEN = re.compile(r"[0-9A-Za-z_-]{1,64}")


def log_line(msg: str, now: float | None = None) -> str:
    """One log line: UTC time (``now``, default the current time) and the event."""
    now = time.time() if now is None else now
    stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(now))
    return f"{stamp}.{int(now % 1 * 1000):03d}Z ldcore.sync: {msg}"


class LogWriter:
    """A :data:`Log` that never blocks its caller: each event is stamped when it happens and
    queued, and a thread of its own writes the lines to ``stream``. If the stream blocks and
    the queue fills (``max_lines``), further lines are counted and dropped, and the count is
    written once the stream takes lines again."""

    def __init__(self, stream: TextIO, max_lines: int = 10_000) -> None:
        self.stream = stream
        self.dropped = 0
        self._queue: queue.Queue[str | None] = queue.Queue(maxsize=max_lines)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._write, name="ldcore.sync log", daemon=True)
        self._thread.start()

    def __call__(self, msg: str) -> None:
        try:
            self._queue.put_nowait(log_line(msg))
        except queue.Full:
            with self._lock:
                self.dropped += 1

    def _write(self) -> None:
        while True:
            line = self._queue.get()
            if line is None:
                return
            with self._lock:
                dropped, self.dropped = self.dropped, 0
            try:
                if dropped:
                    line = log_line(f"({dropped} log lines dropped: the log blocked)\n") + line
                print(line, file=self.stream, flush=True)
            except (OSError, ValueError):
                pass  # a closed or broken log must not stop the run

    def close(self, timeout_s: float = 5.0) -> None:
        """Writes what is queued (waiting at most ``timeout_s``) and stops the thread."""
        try:
            self._queue.put(None, timeout=timeout_s)
        except queue.Full:
            return
        self._thread.join(timeout_s)


def other_arm(arm: Arm) -> Arm:
    """The arm that is not ``arm``."""
    return "right" if arm == "left" else "left"


def as_arm(text: str) -> Arm | None:
    """``text`` as an arm, or ``None`` if it names none."""
    return next((arm for arm in ARMS if text == arm), None)


def parse_count(token: str) -> int:
    """A count as URScript's ``to_str`` writes it (``17``, or ``17.0``), ``0..=MAX_COUNT``;
    ``ValueError`` for anything else (``-1``, ``1e9``, ``inf``, ``nan``, ``2.5``)."""
    if not _COUNT.fullmatch(token):
        raise ValueError(f"count {token!r} is not a whole number")
    n = int(token.split(".")[0])
    if n > MAX_COUNT:
        raise ValueError(f"count {token!r} is above {MAX_COUNT}")
    return n


def parse_line(line: str) -> tuple[Arm, int, int]:
    """``"left 17 42"`` -> ``("left", 17, 42)``; ``ValueError`` for anything else."""
    parts = line.split()
    arm = as_arm(parts[0]) if len(parts) == 3 else None
    if arm is None:
        raise ValueError(f"expected '<left|right> <done> <need>', got {line[:80]!r}")
    return arm, parse_count(parts[1]), parse_count(parts[2])


def parse_ip(text: str) -> IpAddress:
    """An IP address (IPv4-mapped IPv6 addresses as IPv4); ``ValueError`` otherwise."""
    ip = ipaddress.ip_address(text.split("%")[0])
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        return ip.ipv4_mapped
    return ip


def write_json_atomic(path: Path, obj: object, durable: bool = True) -> None:
    """Writes ``obj`` to ``path`` through a temporary file and a rename (``durable``: synced
    to the disk first, so that a power loss keeps it too; a killed process keeps it anyway)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass(frozen=True)
class RunIds:
    """What both scripts of one run carry."""

    run_id: str
    plan_hash: str


@dataclass
class ArmProgress:
    """Where one arm's program stands, as the state file keeps it."""

    part: int = 0  # the part running, or the last that ran (0: none yet)
    done: int = 0  # its count of finished windows
    ended: bool = False  # that part has ended (its ``part`` line came)
    finished: bool = False  # the last part said ``bye``


def read_state(path: Path, ids: RunIds) -> dict[Arm, ArmProgress]:
    """Each arm's progress from a state file of the run ``ids``; ``ValueError`` naming what
    is wrong (unreadable, another run, a value out of range)."""
    try:
        s = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read the state file {path}: {e}") from None
    if not isinstance(s, dict) or s.get("format") != STATE_FORMAT:
        raise ValueError(f"{path}: not a coordinator's state file ({STATE_FORMAT!r})")
    if (s.get("run_id"), s.get("plan_hash")) != (ids.run_id, ids.plan_hash):
        theirs, ours = (s.get("run_id"), s.get("plan_hash")), (ids.run_id, ids.plan_hash)
        raise ValueError(f"{path}: the state of run {theirs}, this run is {ours}")
    out: dict[Arm, ArmProgress] = {}
    arms = s.get("arms")
    for arm in ARMS:
        a = arms.get(arm) if isinstance(arms, dict) else None
        keys = ("part", "done", "ended", "finished")
        if not (
            isinstance(a, dict)
            and set(a) == set(keys)
            and all(type(a[k]) is int and 0 <= a[k] <= MAX_COUNT for k in keys[:2])
            and all(type(a[k]) is bool for k in keys[2:])
        ):
            raise ValueError(f"{path}: {arm}: expected part, done, ended and finished, got {a!r}")
        out[arm] = ArmProgress(**a)
    return out


def _later(delay_s: float, call: Callable[[Arm, int], None], arm: Arm, n: int) -> None:
    """``call(arm, n)`` in ``delay_s`` seconds, on a timer thread."""
    timer = threading.Timer(delay_s, call, args=(arm, n))
    timer.daemon = True
    timer.start()


class _Conn:
    """One connection of an arm's program: its answers are written under a lock (a fault
    sends ``(-1)`` from any thread)."""

    def __init__(self, arm: Arm, sock: socket.socket) -> None:
        self.arm = arm
        self.sock = sock
        self.role: Role | None = None
        self.part = 0
        self.lock = threading.Lock()

    def send(self, n: int) -> None:
        with self.lock:
            try:
                self.sock.sendall(f"({n})\n".encode("ascii"))
            except OSError:
                pass  # a lost connection is the reader's to report


class Progress:
    """The run's state: each arm's part and count of finished windows (:class:`ArmProgress`),
    the connections of the parts running, the waits (for the log), and the latched fault."""

    def __init__(
        self,
        log: Log | None = None,
        windows: dict[Arm, int] | None = None,
        parts: dict[Arm, int] | None = None,
        part_timeout_s: float = DEFAULT_PART_TIMEOUT_S,
        *,
        ids: RunIds | None = None,
        state_path: Path | None = None,
        resume: dict[Arm, ArmProgress] | None = None,
        link_timeout_s: float = DEFAULT_TIMEOUT_S,
    ) -> None:
        self.arms = {arm: replace((resume or {}).get(arm, ArmProgress())) for arm in ARMS}
        self.windows, self.parts = windows, parts  # each arm's windows and parts, if known
        self.part_timeout_s, self.link_timeout_s = part_timeout_s, link_timeout_s
        self.ids, self.state_path = ids, state_path
        # the arm's part has said hello here (a resumed coordinator expects the part it holds
        # again); it has its link; connections let in from its address for this part
        self.hello_ok: dict[Arm, bool] = dict.fromkeys(ARMS, False)
        self.linked: dict[Arm, bool] = dict.fromkeys(ARMS, False)
        self.admitted: dict[Arm, int] = dict.fromkeys(ARMS, 0)
        self.waiting: dict[Arm, int] = {}
        self.fault: str | None = None
        self.cond = threading.Condition()
        self.log: Log = log if log is not None else (lambda _msg: None)
        self._conns: list[_Conn] = []
        self._saving = False
        if resume is not None:
            at = ", ".join(f"{a} part {p.part} at {p.done}" for a, p in resume.items())
            self.log(f"resuming: {at}")
        self._save()

    @property
    def done(self) -> dict[Arm, int]:
        """Each arm's count of finished windows."""
        return {arm: self.arms[arm].done for arm in ARMS}

    @property
    def finished(self) -> set[Arm]:
        """The arms that said ``bye``."""
        return {arm for arm in ARMS if self.arms[arm].finished}

    @property
    def complete(self) -> bool:
        return self.fault is None and self.finished == set(ARMS)

    def state(self) -> dict[str, Any]:
        """What the state file holds."""
        return {
            "format": STATE_FORMAT,
            "run_id": self.ids.run_id if self.ids else None,
            "plan_hash": self.ids.plan_hash if self.ids else None,
            "arms": {arm: asdict(self.arms[arm]) for arm in ARMS},
            "fault": self.fault,
            "complete": self.complete,
        }

    def _save(self) -> None:
        """Writes the state file (called under the lock, before a count is passed on); a
        state that cannot be written is a fault."""
        if self.state_path is None or self._saving:
            return
        self._saving = True
        try:
            write_json_atomic(self.state_path, self.state())
        except OSError as e:
            self.trip(f"cannot write the state file {self.state_path}: {e}")
        finally:
            self._saving = False

    def trip(self, reason: str) -> None:
        """Latches a fault (the first reason is kept): every connection is sent ``(-1)``,
        every beat is answered ``(-1)`` from now on."""
        with self.cond:
            if self.fault is not None:
                self.log(f"also: {reason}")
                return
            self.fault = reason
            self.log(f"FAULT: {reason}; both arms held for the rest of this run")
            for conn in self._conns:
                conn.send(FAULT)
            self.waiting.clear()
            self._save()
            self.cond.notify_all()

    def attach(self, conn: _Conn) -> None:
        with self.cond:
            self._conns.append(conn)
            if self.fault is not None:
                conn.send(FAULT)

    def detach(self, conn: _Conn) -> None:
        with self.cond:
            if conn in self._conns:
                self._conns.remove(conn)
            self.cond.notify_all()

    def admit(self, arm: Arm, host: str) -> bool:
        """A connection from ``arm``'s address: at most two (sync and link) per part; a
        third waits ``RECONNECT_GRACE_S`` for the part's end, else it is a fault."""
        with self.cond:
            if self.admitted[arm] >= 2 and self.fault is None:
                self.cond.wait_for(
                    lambda: self.admitted[arm] < 2 or self.fault is not None,
                    timeout=RECONNECT_GRACE_S,
                )
            if self.admitted[arm] >= 2 and self.fault is None:
                part = f"part {self.arms[arm].part} has its sync and link"
                self.trip(f"a third connection from the {arm} arm's address {host} ({part})")
                return False
            self.admitted[arm] += 1
            return True

    def beat(self, arm: Arm) -> int:
        """The answer to a beat of ``arm``: the other arm's count, or ``FAULT``."""
        with self.cond:
            return FAULT if self.fault is not None else self.arms[other_arm(arm)].done

    def running(self, arm: Arm, n: int) -> bool:
        """Part ``n`` of ``arm`` runs (its hello accepted, its end not yet come)."""
        a = self.arms[arm]
        return self.hello_ok[arm] and a.part == n and not (a.ended or a.finished)

    def expected(self, arm: Arm) -> int | None:
        """The part whose hello is expected next (``None`` while one runs, after ``bye``)."""
        a = self.arms[arm]
        if a.finished or (self.hello_ok[arm] and not a.ended):
            return None
        return a.part + 1 if a.part == 0 or a.ended else a.part

    def ended(self, arm: Arm, n: int) -> bool:
        """Part ``n`` of ``arm`` has come to its end line (``part`` or ``bye``)."""
        a = self.arms[arm]
        return a.part > n or (a.part == n and (a.ended or a.finished))

    def report(self, arm: Arm, done: int, need: int = 0) -> None:
        """Records that ``arm`` has finished ``done`` windows (written to the state file
        before the other arm can see it) and waits, for the log, until the other arm has
        finished ``need``. Counts going backwards or beyond the scripts latch a fault; after
        a fault a count is still recorded (where the arm stands), never passed on."""
        other = other_arm(arm)
        with self.cond:
            held = self.arms[arm].done
            if done < held:
                why = f"{arm} reports {done} finished windows after {held}"
                self.trip(f"{why} (count going backwards: a restarted program?)")
                return
            if self.windows is not None:
                if done > self.windows[arm]:
                    self.trip(f"{arm} reports {done} windows, its script has {self.windows[arm]}")
                    return
                if need > self.windows[other] and self.fault is None:
                    self.trip(
                        f"{arm} waits for {need} windows of {other}, "
                        f"whose script has {self.windows[other]}"
                    )
                    return
            if self.fault is not None:
                if done > held:
                    self.arms[arm].done = done
                    self._save()
                    self.log(f"{arm} done {done} after the fault (recorded, not passed on)")
                return
            self.log(f"{arm} done {done} need {need}")
            if done > held:
                self.arms[arm].done = done
                self._save()
                self.cond.notify_all()
                if self.waiting.get(other, MAX_COUNT + 1) <= done:
                    del self.waiting[other]
                    self.log(f"{other} released at {arm} {done}")
            if need > 0:
                if self.arms[other].done >= need:
                    self.log(f"{arm} released at {other} {self.arms[other].done}")
                else:
                    self.waiting[arm] = need
                    self.log(f"{arm} waits: {other} at {self.arms[other].done} < {need}")

    def begin_part(self, arm: Arm, n: int, entry: int) -> bool:
        """A hello of part ``n`` entering at ``entry`` finished windows: accepted if it is
        the part the arm runs next and ``entry`` the count held, else a fault."""
        with self.cond:
            if self.fault is not None:
                return False
            a, total = self.arms[arm], (self.parts or {}).get(arm)
            want = self.expected(arm)
            if want is None:
                now = "after bye" if a.finished else f"while part {a.part} runs"
                self.trip(f"{arm}: hello of part {n} {now}")
                return False
            if n != want:
                what = "a part skipped" if n > want else "a part repeated"
                self.trip(f"{arm}: part {n} connected, expected part {want} ({what})")
                return False
            if total is not None and n > total:
                self.trip(f"{arm}: part {n}, its program has {total}")
                return False
            if entry != a.done:
                self.trip(f"{arm}: part {n} enters at {entry} finished windows, it holds {a.done}")
                return False
            a.part, a.ended = n, False
            self.hello_ok[arm], self.linked[arm] = True, False
            self._save()
            self.cond.notify_all()
            _later(self.link_timeout_s, self._link_late, arm, n)
            return True

    def _link_late(self, arm: Arm, n: int) -> None:
        with self.cond:
            if self.running(arm, n) and not self.linked[arm] and self.fault is None:
                after = f"{self.link_timeout_s:g} s of the hello of part {n}"
                self.trip(f"{arm}: no link connection within {after}")

    def begin_link(self, arm: Arm, n: int) -> bool:
        """``link <arm> <run id> <n>``: accepted for the part running, once."""
        with self.cond:
            if self.fault is not None:
                return False
            if not self.running(arm, n) or self.linked[arm]:
                why = "a second link" if self.running(arm, n) else "no hello of that part"
                self.trip(f"{arm}: link of part {n} ({why}; part {self.arms[arm].part})")
                return False
            self.linked[arm] = True
            return True

    def end_part(self, arm: Arm, n: int, done: int) -> bool:
        """``part <arm> <n> <done>``: part ``n`` ends, having reported ``done`` windows; the
        arm may connect with part ``n + 1`` within ``part_timeout_s``, else a fault."""
        with self.cond:
            a, total = self.arms[arm], (self.parts or {}).get(arm)
            if n != a.part:
                self.trip(f"{arm}: end of part {n} from part {a.part}")
                return False
            if total is not None and n >= total:
                self.trip(f"{arm}: end of part {n} of {total}: the last part ends with bye")
                return False
            if done != a.done:
                self.trip(f"{arm}: part {n} ends at {done} finished windows, it reported {a.done}")
                return False
            a.ended = True
            self.admitted[arm] = 0
            self._save()
            self.cond.notify_all()
            if self.fault is not None:
                return True
            self.log(f"{arm} part {n} ended at {done} windows; part {n + 1} may connect")
            _later(self.part_timeout_s, self._part_late, arm, n + 1)
            return True

    def _part_late(self, arm: Arm, n: int) -> None:
        with self.cond:
            if self.expected(arm) == n and self.fault is None:
                self.trip(f"{arm}: part {n} did not connect within {self.part_timeout_s:g} s")

    def finish(self, arm: Arm) -> None:
        """``bye``: the arm's last part has finished."""
        with self.cond:
            a, total = self.arms[arm], (self.parts or {}).get(arm)
            if total is not None and a.part != total:
                self.trip(f"{arm}: bye from part {a.part} of {total}")
                return
            a.finished = True
            self._save()
            self.log(f"{arm} bye after {a.done} windows")
            if self.complete:
                self.log(f"run complete: left {self.done['left']}, right {self.done['right']}")
            self.cond.notify_all()

    def wait_until(self, cond: Callable[[], bool], timeout: float | None = None) -> bool:
        """Waits (at most ``timeout`` s) until ``cond()`` or a fault; whether ``cond()``."""
        with self.cond:
            self.cond.wait_for(lambda: cond() or self.fault is not None, timeout=timeout)
            return cond()


class _Handler(socketserver.BaseRequestHandler):
    server: Coordinator

    def handle(self) -> None:
        srv, sock = self.server, self.request
        arm = srv.arm_of[parse_ip(self.client_address[0])]
        progress = srv.progress
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(srv.timeout_s)
        conn = _Conn(arm, sock)
        progress.attach(conn)
        rfile = sock.makefile("rb")
        try:
            while True:
                try:
                    raw = rfile.readline(MAX_LINE + 1)
                except OSError as e:  # a timeout too
                    if conn.role == "link" and not isinstance(e, TimeoutError):
                        raw = b""  # a link reset as its thread is killed: as closed
                    else:
                        if self._alive(conn):
                            lost = "" if isinstance(e, TimeoutError) else f"connection lost ({e})"
                            why = lost or f"no line for {srv.timeout_s:g} s"
                            progress.trip(f"{arm}: {why} ({self._what(conn)})")
                        return
                if not raw:
                    self._closed(conn)
                    return
                bad = f"line longer than {MAX_LINE} bytes" if len(raw) > MAX_LINE else None
                if not (bad or raw.endswith(b"\n")):
                    bad = "disconnected in the middle of a line"
                if not (bad or raw.isascii()):
                    bad = f"malformed line (not ASCII) {raw[:40]!r}"
                if bad:
                    progress.trip(f"{arm}: {bad}")
                    return
                line = raw.decode("ascii").strip()
                if conn.role is None:
                    self._first(conn, line)
                elif conn.role == "link":
                    self._link_line(conn, line)
                else:
                    self._sync_line(conn, line)
        finally:
            progress.detach(conn)
            rfile.close()

    @staticmethod
    def _what(conn: _Conn) -> str:
        return f"the {conn.role} connection of part {conn.part}" if conn.role else "no hello"

    def _alive(self, conn: _Conn) -> bool:
        """The connection's part is still running (a connection before its hello counts)."""
        return conn.role is None or self.server.progress.running(conn.arm, conn.part)

    def _closed(self, conn: _Conn) -> None:
        """The program closed the connection: the end of a part that has ended, else a fault
        (a link closing first has ``RECONNECT_GRACE_S`` for the part's end line)."""
        progress, arm = self.server.progress, conn.arm
        if conn.role == "link" and progress.running(arm, conn.part):
            progress.wait_until(lambda: not progress.running(arm, conn.part), RECONNECT_GRACE_S)
        if not self._alive(conn):
            progress.log(f"{arm}: the {conn.role} connection of part {conn.part} closed")
        elif progress.fault is None:
            what = "disconnected before bye" if conn.role != "link" else "the link closed"
            progress.trip(f"{arm} {what} (part {conn.part or '?'} not at its end)")

    def _first(self, conn: _Conn, line: str) -> None:
        """The first line: a hello (the sync channel) or a link line."""
        srv, arm = self.server, conn.arm
        progress, ids = srv.progress, srv.ids
        parts = line.split()
        kind = parts[0] if parts else ""
        conn.role = "sync" if kind == "hello" else "link"
        if progress.fault is not None:
            conn.send(FAULT)
            return
        try:
            if len(parts) != {"hello": 6, "link": 4}.get(kind):
                raise ValueError(
                    f"expected 'hello {arm} <run id> <plan hash> <part> <entry>' or "
                    f"'link {arm} <run id> <part>', got {line[:80]!r}"
                )
            if parts[1] != arm:
                raise ValueError(f"the {arm} arm's controller says {kind} as {parts[1][:10]!r}")
            if parts[2] != ids.run_id:
                raise ValueError(f"run id {parts[2][:64]!r}, this run is {ids.run_id!r}")
            if kind == "hello" and parts[3] != ids.plan_hash:
                raise ValueError(f"plan hash {parts[3][:64]!r}, this run's is {ids.plan_hash!r}")
            n = parse_count(parts[4] if kind == "hello" else parts[3])
            entry = parse_count(parts[5]) if kind == "hello" else 0
        except ValueError as e:
            progress.trip(f"{arm}: {kind or 'first line'}: {e}")
            conn.send(FAULT)
            return
        conn.part = n
        if kind == "link" and progress.begin_link(arm, n):
            progress.log(f"{arm} link: part {n}")
            conn.send(0)
        elif kind == "hello" and progress.begin_part(arm, n, entry):
            progress.log(f"{arm} hello: run {parts[2]}, plan {parts[3]}, part {n}, entry {entry}")
            conn.sock.settimeout(None)  # the link beats; this channel is quiet between reports
            conn.send(0)
        else:
            conn.send(FAULT)

    def _link_line(self, conn: _Conn, line: str) -> None:
        progress, arm = self.server.progress, conn.arm
        if line == "beat" or progress.fault is not None:
            conn.send(progress.beat(arm))
        else:
            progress.trip(f"{arm}: {line[:40]!r} on the link channel, which only beats")

    def _sync_line(self, conn: _Conn, line: str) -> None:
        progress, arm = self.server.progress, conn.arm
        parts = line.split()
        try:
            if not progress.running(arm, conn.part):
                after = "bye" if progress.arms[arm].finished else "the end of its part"
                raise ValueError(f"line after {after} {line[:40]!r}")
            if line == "beat":
                raise ValueError("a beat on the sync channel (beats go on the link channel)")
            if line == "bye":
                progress.finish(arm)
            elif parts[:1] == ["part"]:
                if len(parts) != 4 or parts[1] != arm:
                    raise ValueError(f"expected 'part {arm} <n> <done>', got {line[:80]!r}")
                if progress.end_part(arm, parse_count(parts[2]), parse_count(parts[3])):
                    conn.sock.settimeout(self.server.timeout_s)
            else:
                who, done, need = parse_line(line)
                if who != arm:
                    raise ValueError(f"{arm}'s controller reports as {who}: {line!r}")
                progress.report(arm, done, need)
        except ValueError as e:
            if progress.fault is None:
                progress.trip(f"{arm}: malformed line: {e}")


class Coordinator(socketserver.ThreadingTCPServer):
    """The listening socket; ``progress`` is the run's state."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(
        self,
        address: tuple[str, int],
        *,
        left: str,
        right: str,
        ids: RunIds,
        timeout_s: float = DEFAULT_TIMEOUT_S,
        **progress: Any,
    ) -> None:
        """``progress``: :class:`Progress`'s keywords (``windows``, ``parts``, ``log``,
        ``part_timeout_s``, ``state_path``, ``resume``)."""
        ips: dict[Arm, IpAddress] = {"left": parse_ip(left), "right": parse_ip(right)}
        if ips["left"] == ips["right"]:
            raise ValueError(f"left and right have the same address {left}")
        for name, token in (("run id", ids.run_id), ("plan hash", ids.plan_hash)):
            if not _TOKEN.fullmatch(token):
                raise ValueError(f"{name} {token!r}: expected 1-64 letters, digits, '-' or '_'")
        for name, value in (("", timeout_s), ("part ", progress.get("part_timeout_s", 1.0))):
            if not value > 0:
                raise ValueError(f"{name}timeout must be > 0 s, got {value}")
        self.arm_of: dict[IpAddress, Arm] = {ip: arm for arm, ip in ips.items()}
        self.ids = ids
        self.timeout_s = timeout_s
        if ":" in address[0]:
            self.address_family = socket.AF_INET6
        super().__init__(address, _Handler)
        self.progress = Progress(ids=ids, link_timeout_s=timeout_s, **progress)

    def verify_request(self, request: Any, client_address: Any) -> bool:
        host = str(client_address[0])
        try:
            arm = self.arm_of.get(parse_ip(host))
        except ValueError:
            arm = None
        if arm is None:
            self.progress.log(f"refused {host}: not a controller address of this run")
            return False
        if not self.progress.admit(arm, host):
            _Conn(arm, request).send(FAULT)
            return False
        self.progress.log(f"{arm} connected from {host}")
        return True


def serve(
    host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, *, run_id: str, plan_hash: str, **kw: Any
) -> tuple[Coordinator, Progress]:
    """Starts the coordinator in a background thread (keywords: :class:`Coordinator`'s);
    returns the server (``server_address`` gives the port when ``port`` is 0; ``shutdown()``
    stops it) and the run's progress."""
    server = Coordinator((host, port), ids=RunIds(run_id, plan_hash), **kw)
    threading.Thread(target=server.serve_forever, args=(0.1,), daemon=True).start()
    return server, server.progress


@dataclass(frozen=True)
class ScriptRun:
    """What the scripts of a run folder say about the run."""

    ids: RunIds
    host: str
    port: int
    windows: dict[Arm, int]
    parts: dict[Arm, list[Path]]
    """Each arm's program files in the order they run."""
    folder: Path
    """The run folder (the one that holds ``scripts/``)."""


_VAR = re.compile(r'^\s*(LD_RUN_ID|LD_PLAN_HASH|LD_SYNC_HOST|LD_SYNC_PORT)\s*=\s*"?([^"\s]*)"?\s*$')
_CALL = re.compile(r"^\s*ld_sync\((\d+), (\d+)\)\s*$")
_KEYS = ("LD_RUN_ID", "LD_PLAN_HASH", "LD_SYNC_HOST", "LD_SYNC_PORT")


def fnv1a64(data: bytes) -> str:
    """FNV-1a 64 of ``data``, 16 hex digits (the manifest's file hash, as ld-cli writes it)."""
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def find_manifest(folder: Path) -> Path | None:
    """``scripts.json`` in ``folder`` or in ``folder/scripts`` (a run folder), if there."""
    for path in (folder / MANIFEST, folder / "scripts" / MANIFEST):
        if path.is_file():
            return path
    return None


def read_manifest(path: Path) -> dict[str, Any]:
    """The manifest, checked against the files it lists (each there, of its size and hash,
    in order from part 1 without a gap); ``ValueError`` naming what is wrong."""
    try:
        m = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"cannot read {path}: {e}") from None
    if not isinstance(m, dict) or not all(isinstance(m.get(a), dict) for a in ARMS):
        raise ValueError(f"{path}: not a scripts manifest (no left and right)")
    for key in ("run_id", "plan_hash"):
        if not isinstance(m.get(key), str):
            raise ValueError(f"{path}: no {key}")
    for arm in ARMS:
        parts = m[arm].get("parts")
        if not isinstance(parts, list) or not parts:
            raise ValueError(f"{path}: no parts for {arm}")
        for k, part in enumerate(parts, start=1):
            if not isinstance(part, dict) or part.get("part") != k:
                raise ValueError(f"{path}: {arm}'s part {k} is missing (parts out of order)")
            name = part.get("file")
            if not isinstance(name, str) or "/" in name or "\\" in name or name.startswith("."):
                raise ValueError(f"{path}: {arm} part {k}: bad file name {name!r}")
            file = path.parent / name
            try:
                data = file.read_bytes()
            except OSError as e:
                raise ValueError(f"{arm} part {k}: cannot read {file}: {e}") from None
            if len(data) != part.get("bytes") or fnv1a64(data) != part.get("fnv1a64"):
                raise ValueError(
                    f"{file}: not the file {path.name} lists (size or hash differs: "
                    "changed, or of another run?)"
                )
    return m


def _script_values(path: Path) -> tuple[dict[str, str], int]:
    """The handshake variables of a script and its last sync point's count."""
    values: dict[str, str] = {}
    last = 0
    try:
        with path.open(encoding="utf-8") as f:
            for line in f:
                if m := _CALL.match(line):
                    last = max(last, int(m[1]))
                elif (m := _VAR.match(line)) and m[1] not in values:
                    values[m[1]] = m[2]
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"cannot read {path}: {e}") from None
    missing = [k for k in _KEYS if k not in values]
    if missing:
        raise ValueError(f"{path} has no {', '.join(missing)} (written by an older ld-cli?)")
    return values, last


def read_run(folder: Path) -> ScriptRun:
    """Reads a run's scripts: the parts ``scripts.json`` lists (in ``folder`` or
    ``folder/scripts``); ``ValueError`` if the manifest or a part is missing, a part lacks the
    handshake variables or differs from the manifest, or two disagree."""
    manifest = find_manifest(folder)
    if manifest is None:
        raise ValueError(f"{folder}: no {MANIFEST} (or scripts/{MANIFEST}): run ld-cli run")
    m = read_manifest(manifest)
    files = {arm: [manifest.parent / p["file"] for p in m[arm]["parts"]] for arm in ARMS}
    seen = {path: _script_values(path) for arm in ARMS for path in files[arm]}
    windows = {arm: max(seen[path][1] for path in files[arm]) for arm in ARMS}
    (first, (v, _)), *rest = seen.items()
    for path, (values, _) in rest:
        for key, value in v.items():
            if values[key] != value:
                raise ValueError(
                    f"{first.name} and {path.name} disagree on {key}: "
                    f"{value!r} and {values[key]!r} (scripts of two runs?)"
                )
    if (m["run_id"], m["plan_hash"]) != (v["LD_RUN_ID"], v["LD_PLAN_HASH"]):
        raise ValueError(f"{manifest}: run id or plan hash differs from its scripts'")
    try:
        port = int(v["LD_SYNC_PORT"])
    except ValueError:
        raise ValueError(f"LD_SYNC_PORT {v['LD_SYNC_PORT']!r} is not a port") from None
    ids = RunIds(v["LD_RUN_ID"], v["LD_PLAN_HASH"])
    return ScriptRun(ids, v["LD_SYNC_HOST"], port, windows, files, manifest.parent.parent)


def main(argv: list[str] | None = None, log: Log | None = None) -> int:
    """The command line: 0 when both arms said bye, 3 after a fault (on Ctrl-C), 1 when
    stopped before the end, 2 for bad arguments. ``log``: where events go (default a
    :class:`LogWriter` on stderr, or on ``--log FILE``)."""
    ap = argparse.ArgumentParser(prog="python -m ldcore.sync", description=__doc__.split("\n")[0])
    add = ap.add_argument
    add("--left", required=True, metavar="IP", help="the left controller's address")
    add("--right", required=True, metavar="IP", help="the right controller's address")
    add("--run", type=Path, metavar="DIR", help="run folder: ids, address, windows, parts")
    add("--run-id", help="the run id both scripts carry (LD_RUN_ID), without --run")
    add("--plan-hash", help="their plan hash (LD_PLAN_HASH), without --run")
    add("--host", help=f"listen here (default: the scripts' LD_SYNC_HOST, else {DEFAULT_HOST})")
    add("--port", type=int, help=f"default: the scripts' or {DEFAULT_PORT}")
    add("--timeout", type=float, default=DEFAULT_TIMEOUT_S, help="fault after this long (s) "
        f"without a beat from an arm (default {DEFAULT_TIMEOUT_S:g})")  # fmt: skip
    add("--part-timeout", type=float, default=DEFAULT_PART_TIMEOUT_S, help="fault when an arm's "
        f"next part has not connected this long (s) after the one before ended "
        f"(default {DEFAULT_PART_TIMEOUT_S:g})")  # fmt: skip
    add("--state", type=Path, metavar="FILE", help=f"keep the state here (default with --run: "
        f"{STATE_FILE} in the run folder)")  # fmt: skip
    add("--resume", type=Path, metavar="STATE", help="start from this state file")
    add("--log", type=Path, metavar="FILE", help="append the log here, not to stderr")
    args = ap.parse_args(argv)
    writer: LogWriter | None = None
    if log is None:
        try:
            stream = sys.stderr if args.log is None else args.log.open("a", encoding="utf-8")
        except OSError as e:
            print(f"error: cannot open the log {args.log}: {e}", file=sys.stderr)
            return 2
        writer = LogWriter(stream)
        log = writer
    try:
        return _serve(args, ap, log)
    finally:
        if writer is not None:
            writer.close()
            if writer.stream is not sys.stderr:
                writer.stream.close()


def state_to_start(
    ids: RunIds, state_path: Path | None, resume: Path | None
) -> dict[Arm, ArmProgress] | None:
    """What a coordinator starts from: the state file ``resume`` (checked against ``ids``), or
    nothing; ``ValueError`` when ``state_path`` holds an unfinished run and no resume is
    asked for (a fresh start would overwrite where the arms stand)."""
    if resume is not None:
        return read_state(resume, ids)
    if state_path is not None and state_path.exists():
        try:
            saved = json.loads(state_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            saved = None
        if not (isinstance(saved, dict) and saved.get("complete") is True):
            what = f"{state_path} holds a run that did not finish: resume it (--resume)"
            raise ValueError(f"{what} or remove it to start from the beginning")
    return None


def _serve(args: argparse.Namespace, ap: argparse.ArgumentParser, log: Log) -> int:
    """``main`` after the arguments and the log."""
    kw: dict[str, Any] = {"log": log, "part_timeout_s": args.part_timeout}
    host, port = args.host or DEFAULT_HOST, args.port or DEFAULT_PORT
    state_path: Path | None = args.state or args.resume
    if args.run is not None:
        if args.run_id or args.plan_hash:
            ap.error("give --run or --run-id and --plan-hash, not both")
        try:
            run = read_run(args.run)
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        ids = run.ids
        kw.update(windows=run.windows, parts={arm: len(run.parts[arm]) for arm in ARMS})
        host, port = args.host or run.host, args.port or run.port
        state_path = state_path or run.folder / STATE_FILE
    elif args.run_id and args.plan_hash:
        ids = RunIds(args.run_id, args.plan_hash)
    else:
        ap.error("give --run DIR, or both --run-id and --plan-hash")
    try:
        kw["resume"] = state_to_start(ids, state_path, args.resume)
        server = Coordinator(
            (host, port), left=args.left, right=args.right, ids=ids, timeout_s=args.timeout,
            state_path=state_path, **kw,
        )  # fmt: skip
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"error: cannot listen on {host}:{port}: {e}", file=sys.stderr)
        return 2
    parts = kw.get("parts")
    progress = server.progress
    threading.Thread(target=server.serve_forever, daemon=True).start()
    log(
        f"listening on {host}:{port} for left {args.left}, right {args.right}; "
        f"run {ids.run_id}, plan {ids.plan_hash}"
        + (f", parts left {parts['left']}, right {parts['right']}" if parts else "")
        + (f"; state {state_path}" if state_path else "")
        + "; Ctrl-C to stop"
    )
    try:
        while not progress.complete:
            with progress.cond:
                progress.cond.wait(timeout=1.0)
    except KeyboardInterrupt:
        pass
    finally:
        server.shutdown()
        server.server_close()
    if progress.complete:
        return 0
    return 3 if progress.fault is not None else 1


if __name__ == "__main__":
    sys.exit(main())
