"""Handshake coordinator for the two arms' URScript programs: ``python -m ldcore.sync``.

``ld-cli run`` writes ``left.script`` and ``right.script`` so that on a real cell the two
controllers keep the verified order whatever their real speeds: each program calls
``ld_sync(done, need)`` at its sync points, which sends ``"<arm> <done> <need>"`` (one line) to
this coordinator over TCP. ``done`` is how many of its timeline windows the arm has finished;
if ``need`` is above 0 the arm waits until the coordinator answers ``"(<n>)"``, sent once the
other arm has reported ``n >= need`` finished windows. Lines with ``need`` 0 are reports only
and get no answer.

Run it on a PC both controllers reach, at the address the scripts name (``LD_SYNC_HOST``,
``ld-cli run --sync HOST:PORT``), start it before the programs, and start it afresh for each
run (it keeps the counts of one run).
"""

from __future__ import annotations

import argparse
import socket
import socketserver
import sys
import threading
from collections.abc import Callable

ARMS = ("left", "right")
DEFAULT_PORT = 30100


class Progress:
    """The two arms' counts of finished windows, and waiting for them."""

    def __init__(self, log: Callable[[str], None] | None = None) -> None:
        self.done = dict.fromkeys(ARMS, 0)
        self.cond = threading.Condition()
        self.log = log

    def report(self, arm: str, done: int) -> None:
        """Records that ``arm`` has finished ``done`` windows (counts only grow)."""
        with self.cond:
            if done > self.done[arm]:
                self.done[arm] = done
                self.cond.notify_all()

    def wait_for(self, arm: str, need: int, timeout: float | None = None) -> int | None:
        """Waits until the arm other than ``arm`` has finished ``need`` windows; its count, or
        ``None`` on timeout."""
        other = ARMS[1 - ARMS.index(arm)]
        with self.cond:
            if self.cond.wait_for(lambda: self.done[other] >= need, timeout=timeout):
                return self.done[other]
            return None


def parse_line(line: str) -> tuple[str, int, int]:
    """``"left 17 42"`` -> ``("left", 17, 42)``; ``ValueError`` for anything else."""
    parts = line.split()
    if len(parts) != 3 or parts[0] not in ARMS:
        raise ValueError(f"expected '<left|right> <done> <need>', got {line!r}")
    done, need = (int(float(p)) for p in parts[1:])
    if done < 0 or need < 0:
        raise ValueError(f"counts must be >= 0, got {line!r}")
    return parts[0], done, need


class _Handler(socketserver.StreamRequestHandler):
    server: _Server

    def handle(self) -> None:
        # answers are one short line each: send them at once
        self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        progress = self.server.progress
        for raw in self.rfile:
            line = raw.decode("ascii", "replace").strip()
            if not line:
                continue
            try:
                arm, done, need = parse_line(line)
            except ValueError as e:
                self.server.say(f"ignored: {e}")
                continue
            progress.report(arm, done)
            if need > 0:
                other = progress.wait_for(arm, need)
                self.wfile.write(f"({other})\n".encode("ascii"))
                self.wfile.flush()


class _Server(socketserver.ThreadingTCPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address: tuple[str, int], progress: Progress, quiet: bool) -> None:
        super().__init__(address, _Handler)
        self.progress = progress
        self.quiet = quiet

    def say(self, msg: str) -> None:
        if not self.quiet:
            print(msg, file=sys.stderr, flush=True)


def serve(
    host: str = "0.0.0.0", port: int = DEFAULT_PORT, *, quiet: bool = False
) -> tuple[_Server, Progress]:
    """Starts the coordinator in a background thread; returns the server (``server_address``
    gives the port when ``port`` is 0; ``shutdown()`` stops it) and the shared progress."""
    progress = Progress()
    server = _Server((host, port), progress, quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, progress


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ldcore.sync", description=__doc__.split("\n")[0])
    ap.add_argument("--host", default="0.0.0.0", help="address to listen on (default: all)")
    ap.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"default {DEFAULT_PORT}")
    args = ap.parse_args(argv)
    try:
        server, progress = serve(args.host, args.port)
    except OSError as e:
        print(f"error: cannot listen on {args.host}:{args.port}: {e}", file=sys.stderr)
        return 2
    print(f"ldcore.sync: listening on {args.host}:{args.port}; Ctrl-C to stop", file=sys.stderr)
    try:
        last = dict(progress.done)
        while True:
            with progress.cond:
                progress.cond.wait(timeout=5.0)
                now = dict(progress.done)
            if now != last:
                print(f"finished windows: left {now['left']}, right {now['right']}", flush=True)
                last = now
    except KeyboardInterrupt:
        server.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
