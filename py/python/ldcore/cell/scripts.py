"""Plays a run's URScript parts on both controllers through their Dashboard servers.

``python -m ldcore.cell scripts RUN_DIR --left IP --right IP [--remote-dir /programs/ld]``

``ld-cli run`` writes each arm's program in parts of at most 2,000 moves
(``scripts/left.001.script``, ...) with a manifest, ``scripts/scripts.json``. This runner:

1. reads the manifest and checks every part against it (there, in order, of its size and
   FNV-1a 64 hash, all of one run id and plan hash) before it sends anything;
2. starts the handshake coordinator (:mod:`ldcore.sync`) in this process, on the address and
   port the scripts name, accepting only the two controllers' addresses (``--no-coordinator``
   if one already runs elsewhere);
3. asks each controller's Dashboard server (TCP port 29999) that it is in remote control, its
   robot mode ``RUNNING`` and its safety status ``NORMAL``;
4. then per arm, both arms at once, for each part in turn: ``load <remote dir>/<file>``,
   ``play``, polls ``programState`` and ``safetystatus`` until the program has stopped, checks
   that the part reached its end (the coordinator got its ``part`` line, or ``bye`` for the
   last) and that the arm is still ``NORMAL``, and goes on with the next part.

Anything else — a refused command, a protective or other safety stop, a program that stopped
before its end, the coordinator's fault, a lost Dashboard connection — sends ``stop`` to both
arms and ends with one line naming the arm, the part and what was seen (exit 1).

The files must be on the controllers first: the Dashboard server loads programs from the
controller's own disk (its ``/programs`` folder), so copy ``scripts/`` there (``scp -r``) and
give that folder as ``--remote-dir``. UR documents ``load`` for ``.urp`` programs; if your
PolyScope refuses a ``.script`` file, make one ``.urp`` per part on the pendant (a program
whose only node is a Script node of that file) with the same name, and give ``--suffix .urp``.

This module uses the standard library only (importing :mod:`ldcore.cell` also loads NumPy).
Tested here against fake Dashboard servers and simulated programs only.
"""

from __future__ import annotations

import argparse
import socket
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ldcore.errors import LdError, RunnerError
from ldcore.sync import (
    ARMS,
    DEFAULT_PART_TIMEOUT_S,
    DEFAULT_TIMEOUT_S,
    Arm,
    Coordinator,
    LogWriter,
    Progress,
    ScriptRun,
    find_manifest,
    read_run,
    serve,
)

DASHBOARD_PORT = 29999
DEFAULT_POLL_S = 0.2
MAX_REPLY = 4096

Log = Callable[[str], None]


class _CoordinatorFault(LdError):
    """The in-process coordinator has latched a fault (its reason)."""


@dataclass(frozen=True)
class Part:
    arm: Arm
    number: int
    of: int
    local: Path
    remote: str
    """What ``load`` is given."""


def plan_parts(
    run_dir: Path, remote_dir: str | None = None, suffix: str | None = None
) -> tuple[ScriptRun, dict[Arm, list[Part]]]:
    """The run's parts per arm, checked against the manifest (``ValueError`` otherwise), and
    the name each is loaded by on its controller."""
    if find_manifest(run_dir) is None:
        raise ValueError(f"{run_dir}: no scripts.json (or scripts/scripts.json): run ld-cli run")
    run = read_run(run_dir)
    parts: dict[Arm, list[Part]] = {}
    for arm in ARMS:
        files = run.parts[arm]
        parts[arm] = []
        for n, path in enumerate(files, start=1):
            name = path.name if suffix is None else path.stem + suffix
            remote = f"{remote_dir.rstrip('/')}/{name}" if remote_dir else name
            parts[arm].append(Part(arm, n, len(files), path, remote))
    return run, parts


class Dashboard:
    """One controller's Dashboard server: a command line out, one reply line back."""

    def __init__(self, host: str, port: int = DASHBOARD_PORT, timeout_s: float = 10.0) -> None:
        self.host = host
        self.sock = socket.create_connection((host, port), timeout=timeout_s)
        self.rfile = self.sock.makefile("rb")
        self.lock = threading.Lock()
        self.greeting = self._read()

    def _read(self) -> str:
        raw = self.rfile.readline(MAX_REPLY)
        if not raw:
            raise OSError(f"dashboard server {self.host} closed the connection")
        return raw.decode("utf-8", "replace").strip()

    def ask(self, command: str) -> str:
        with self.lock:
            self.sock.sendall(command.encode("ascii") + b"\n")
            return self._read()

    def close(self) -> None:
        try:
            self.rfile.close()
            self.sock.close()
        except OSError:
            pass


def check_ready(arm: Arm, d: Dashboard) -> None:
    """Remote control, robot mode RUNNING, safety NORMAL; ``RunnerError`` otherwise."""
    remote = d.ask("is in remote control")
    if remote.lower() != "true":
        raise RunnerError(f"{arm}: not in remote control ({remote!r}): switch it on the pendant")
    mode = d.ask("robotmode")
    if mode.upper() != "ROBOTMODE: RUNNING":
        raise RunnerError(f"{arm}: robot mode {mode!r}, not RUNNING: power on, release brakes")
    safety = d.ask("safetystatus")
    if safety.upper() != "SAFETYSTATUS: NORMAL":
        raise RunnerError(f"{arm}: {safety!r}, not NORMAL")


class Runner:
    """Plays both arms' parts in turn (see the module)."""

    def __init__(
        self,
        parts: dict[Arm, list[Part]],
        dashboards: dict[Arm, Dashboard],
        progress: Progress | None = None,
        poll_s: float = DEFAULT_POLL_S,
        end_grace_s: float = 3.0,
        start_grace_s: float = 10.0,
        log: Log = print,
    ) -> None:
        self.parts = parts
        self.dash = dashboards
        self.progress = progress
        """The in-process coordinator's state, to check that each part reached its end."""
        self.poll_s = poll_s
        self.end_grace_s = end_grace_s
        """How long after its program stopped a part's end may take to reach the coordinator."""
        self.start_grace_s = start_grace_s
        """How long after ``play`` a program may still show ``STOPPED`` (not started yet)."""
        self.log = log
        self.stopped = threading.Event()
        self.failure: str | None = None
        self.played: dict[Arm, int] = dict.fromkeys(ARMS, 0)
        """The last part each arm played to its end."""
        self.current: dict[Arm, int] = dict.fromkeys(ARMS, 0)
        """The part each arm plays (or played last)."""
        self._lock = threading.Lock()

    def run(self) -> None:
        """Both arms to the end; ``RunnerError`` with the first failure (both arms stopped)."""
        for arm in ARMS:
            try:
                check_ready(arm, self.dash[arm])
            except OSError as e:
                raise RunnerError(f"{arm}: dashboard server: {e}") from None
        threads = [threading.Thread(target=self._arm, args=(a,), daemon=True) for a in ARMS]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if self.failure is not None:
            raise RunnerError(self.failure)

    def _fail(self, msg: str) -> None:
        with self._lock:
            if self.failure is not None:
                return
            self.failure = msg + "; both arms stopped"
            self.stopped.set()
        self.log(f"STOP: {self.failure}")
        for arm in ARMS:
            try:
                reply = self.dash[arm].ask("stop")
                self.log(f"{arm}: stop: {reply}")
            except OSError as e:
                self.log(f"{arm}: stop not sent: {e}")

    def _arm(self, arm: Arm) -> None:
        d = self.dash[arm]
        for part in self.parts[arm]:
            if self.stopped.is_set():
                return
            where = f"{arm} part {part.number} of {part.of} ({part.local.name})"
            self.current[arm] = part.number
            try:
                problem = self._play(d, part)
            except OSError as e:
                problem = f"dashboard server: {e}"
            except _CoordinatorFault as e:
                at = ", ".join(f"{a} in part {self.current[a]}" for a in ARMS)
                self._fail(f"coordinator fault: {e} ({at})")
                return
            if problem is not None:
                self._fail(f"{where}: {problem}")
                return
            if self.stopped.is_set():
                return
            self.played[arm] = part.number
            self.log(f"{where} done")

    def _play(self, d: Dashboard, part: Part) -> str | None:
        """Loads, plays and follows one part: ``None`` when it reached its end, else why not."""
        reply = d.ask(f"load {part.remote}")
        if not reply.startswith("Loading program"):
            return f"load {part.remote}: {reply!r}"
        reply = d.ask("play")
        if not reply.startswith("Starting program"):
            return f"play: {reply!r}"
        self.log(f"{part.arm}: playing part {part.number} of {part.of} ({part.remote})")
        started, t_play = False, time.monotonic()
        while True:
            if self.stopped.is_set():
                return None
            if self.progress is not None and self.progress.fault is not None:
                raise _CoordinatorFault(self.progress.fault)
            safety = d.ask("safetystatus")
            if safety.upper() != "SAFETYSTATUS: NORMAL":
                state = d.ask("programState")
                return f"{safety} (program {state})"
            state = d.ask("programState")
            if state.upper().startswith("STOPPED"):
                if started or time.monotonic() - t_play > self.start_grace_s:
                    break
                if self.progress is not None and self.progress.part[part.arm] >= part.number:
                    break  # it ran (its hello reached the coordinator) between two polls
            elif state.upper().startswith(("PLAYING", "PAUSED")):
                started = True
            else:
                return f"program state {state!r}"
            time.sleep(self.poll_s)
        safety = d.ask("safetystatus")
        if safety.upper() != "SAFETYSTATUS: NORMAL":
            return f"{safety} after the program stopped"
        if self.progress is not None and not self._reached_end(part):
            if self.progress.fault is not None:
                raise _CoordinatorFault(self.progress.fault)
            return "the program stopped before its end (no part line or bye at the coordinator)"
        return None

    def _reached_end(self, part: Part) -> bool:
        """The coordinator has the part's end: the arm waits for its next part, or said bye."""
        assert self.progress is not None
        p = self.progress

        def ended() -> bool:
            if p.fault is not None:
                return False
            if part.number == part.of:
                return part.arm in p.finished
            return p.between.get(part.arm) == part.number + 1

        with p.cond:
            return p.cond.wait_for(ended, timeout=self.end_grace_s)


def start_coordinator(
    run: ScriptRun,
    left: str,
    right: str,
    host: str | None = None,
    port: int | None = None,
    log: Log = print,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    part_timeout_s: float = DEFAULT_PART_TIMEOUT_S,
) -> tuple[Coordinator, Progress]:
    """The run's handshake coordinator in this process (as ``python -m ldcore.sync --run``)."""
    return serve(
        host or run.host,
        run.port if port is None else port,
        left=left,
        right=right,
        run_id=run.ids.run_id,
        plan_hash=run.ids.plan_hash,
        timeout_s=timeout_s,
        windows=run.windows,
        parts={arm: len(run.parts[arm]) for arm in ARMS},
        part_timeout_s=part_timeout_s,
        log=log,
    )


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("run_dir", type=Path, help="run folder (its scripts/), or the scripts folder")
    ap.add_argument("--left", required=True, metavar="IP", help="the left controller's address")
    ap.add_argument("--right", required=True, metavar="IP", help="the right controller's address")
    ap.add_argument(
        "--remote-dir",
        metavar="DIR",
        help="where the parts are on the controllers (e.g. /programs/ld); default: by name",
    )
    ap.add_argument(
        "--suffix",
        help="load each part by this suffix instead of .script (e.g. .urp for wrapper programs)",
    )
    ap.add_argument("--dashboard-port", type=int, default=DASHBOARD_PORT)
    ap.add_argument("--poll", type=float, default=DEFAULT_POLL_S, help="polling period (s)")
    ap.add_argument(
        "--no-coordinator",
        action="store_true",
        help="a coordinator (python -m ldcore.sync) already runs elsewhere",
    )
    ap.add_argument("--sync-host", help="coordinator: address to listen on (default the scripts')")
    ap.add_argument("--part-timeout", type=float, default=DEFAULT_PART_TIMEOUT_S)


def main(args: argparse.Namespace, log: Log | None = None) -> int:
    """0 when both arms played every part, 1 when stopped, 2 for bad input (nothing sent).

    ``log`` defaults to a :class:`~ldcore.sync.LogWriter` on stderr: the coordinator runs in
    this process and logs every wait, so a stderr that blocks must not hold up its replies.
    """
    try:
        run, parts = plan_parts(args.run_dir, args.remote_dir, args.suffix)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if log is not None:
        return _run(args, run, parts, log)
    writer = LogWriter(sys.stderr)
    try:
        return _run(args, run, parts, writer)
    finally:
        writer.close()


def _run(args: argparse.Namespace, run: ScriptRun, parts: dict[Arm, list[Part]], log: Log) -> int:
    server: Coordinator | None = None
    progress: Progress | None = None
    dashboards: dict[Arm, Dashboard] = {}
    try:
        if not args.no_coordinator:
            try:
                server, progress = start_coordinator(
                    run,
                    args.left,
                    args.right,
                    host=args.sync_host,
                    log=log,
                    part_timeout_s=args.part_timeout,
                )
            except (ValueError, OSError) as e:
                print(f"error: coordinator: {e}", file=sys.stderr)
                return 2
        hosts: dict[Arm, str] = {"left": args.left, "right": args.right}
        for arm, host in hosts.items():
            try:
                dashboards[arm] = Dashboard(host, args.dashboard_port)
            except OSError as e:
                print(f"error: {arm}: dashboard server {host}: {e}", file=sys.stderr)
                return 2
            log(f"{arm}: {dashboards[arm].greeting}")
        counts = ", ".join(f"{a} {len(parts[a])}" for a in ARMS)
        log(f"run {run.ids.run_id}: parts {counts}")
        runner = Runner(parts, dashboards, progress, poll_s=args.poll, log=log)
        try:
            runner.run()
        except RunnerError as e:
            print(f"stopped: {e}", file=sys.stderr)
            return 1
        print(f"done: every part played (left {len(parts['left'])}, right {len(parts['right'])})")
        return 0
    finally:
        for d in dashboards.values():
            d.close()
        if server is not None:
            server.shutdown()
            server.server_close()
