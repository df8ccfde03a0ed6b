"""Playing the controllers' side of the handshake (protocol 2) against a coordinator
(``ldcore.sync``): each controller from a loopback address of its own (127.0.0.2 left,
127.0.0.3 right, 127.0.0.4 a stranger) against a coordinator on 127.0.0.1, as the tests of the
coordinator and of its command line do. A :class:`Controller` is one connection; a
:class:`Part` is a program part's two (its sync channel and its link channel)."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator

from ldcore.sync import FAULT, Progress, serve

LEFT, RIGHT, STRANGER = "127.0.0.2", "127.0.0.3", "127.0.0.4"
RUN_ID = "5f0c6e2a9b1d4e7f8a3c2b1d0e9f8a7b"
PLAN_HASH = "9a8b7c6d5e4f3a2b"
SOURCE = {"left": LEFT, "right": RIGHT}

CLOSED = "closed"


class Controller:
    """One connection, as a controller's program: lines out, ``(n)`` answers in."""

    def __init__(self, port: int, source: str, timeout: float = 2.0) -> None:
        self.sock = socket.create_connection(
            ("127.0.0.1", port), timeout=timeout, source_address=(source, 0)
        )
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.buf = b""

    def send(self, line: str | bytes) -> None:
        self.sock.sendall(line if isinstance(line, bytes) else line.encode() + b"\n")

    def try_send(self, line: str) -> None:
        """Sends, if the coordinator has not closed the connection already."""
        try:
            self.send(line)
        except OSError:
            pass

    def answer(self, timeout: float = 2.0) -> int | str | None:
        """The next answer's number, ``CLOSED`` if the coordinator closed the connection,
        ``None`` if nothing came within ``timeout``."""
        deadline = time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.sock.settimeout(left)
            try:
                data = self.sock.recv(4096)
            except TimeoutError:
                return None
            except OSError:
                return CLOSED
            if not data:
                return CLOSED
            self.buf += data
        raw, self.buf = self.buf.split(b"\n", 1)
        text = raw.decode().strip()
        assert text.startswith("(") and text.endswith(")"), text
        return int(text[1:-1])

    def hello(
        self,
        arm: str,
        part: int = 1,
        entry: int = 0,
        run_id: str = RUN_ID,
        plan_hash: str = PLAN_HASH,
    ) -> int | str | None:
        self.send(f"hello {arm} {run_id} {plan_hash} {part} {entry}")
        return self.answer()

    def close(self) -> None:
        self.sock.close()


class Part:
    """A program part's two connections: ``sync`` (hello, reports, its end) and ``link``
    (beats, each answered with the other arm's count)."""

    def __init__(self, sync: Controller, link: Controller | None, arm: str, n: int) -> None:
        self.sync, self.link, self.arm, self.n = sync, link, arm, n

    @classmethod
    def start(
        cls, port: int, arm: str, n: int = 1, entry: int = 0, plan_hash: str = PLAN_HASH
    ) -> Part:
        """Connects part ``n`` as the generated programs do: the hello (which must be
        accepted), then the link."""
        sync = Controller(port, SOURCE[arm])
        ok = sync.hello(arm, n, entry, plan_hash=plan_hash)
        assert ok == 0, f"{arm}'s hello of part {n} answered {ok}"
        link = Controller(port, SOURCE[arm])
        link.send(f"link {arm} {RUN_ID} {n}")
        ok = link.answer()
        assert ok == 0, f"{arm}'s link of part {n} answered {ok}"
        return cls(sync, link, arm, n)

    def report(self, done: int, need: int = 0) -> None:
        self.sync.send(f"{self.arm} {done} {need}")

    def beat(self, timeout: float = 2.0) -> int | str | None:
        """A beat's answer (the latest, if a fault pushed ``(-1)`` before it)."""
        assert self.link is not None
        self.link.send("beat")
        a = self.link.answer(timeout)
        while isinstance(a, int) and b"\n" in self.link.buf:
            a = self.link.answer(timeout)
        return a

    def other_reaches(self, need: int, timeout: float = 2.0) -> int | str | None:
        """Beats (every 10 ms) until the answer is at least ``need``, ``FAULT``, or none: the
        last answer."""
        deadline = time.monotonic() + timeout
        while True:
            a = self.beat()
            if not isinstance(a, int) or a >= need or a == FAULT:
                return a
            if time.monotonic() > deadline:
                return a
            time.sleep(0.01)

    def end(self, done: int) -> None:
        """``part <arm> <n> <done>``, then both connections closed (the link first, as the
        programs do)."""
        if self.link is not None:
            self.link.close()
        self.sync.send(f"part {self.arm} {self.n} {done}")
        self.sync.close()

    def bye(self) -> None:
        if self.link is not None:
            self.link.close()
        self.sync.send("bye")
        self.sync.close()

    def close(self) -> None:
        for c in (self.sync, self.link):
            if c is not None:
                c.close()


Start = Callable[..., tuple[int, Progress, list[str]]]


def coordinators() -> Iterator[Start]:
    """What the ``start`` fixtures yield: a function that starts a coordinator on 127.0.0.1
    for LEFT and RIGHT (keywords: ``serve``'s) and returns (port, progress, log); every
    coordinator started is stopped afterwards."""
    servers = []

    def go(**kw: object) -> tuple[int, Progress, list[str]]:
        log: list[str] = []
        args: dict[str, object] = {
            "left": LEFT,
            "right": RIGHT,
            "run_id": RUN_ID,
            "plan_hash": PLAN_HASH,
            "log": log.append,
        }
        args.update(kw)
        server, progress = serve("127.0.0.1", 0, **args)  # type: ignore[arg-type]
        servers.append(server)
        return server.server_address[1], progress, log

    yield go
    for s in servers:
        s.shutdown()
        s.server_close()


def wait_until(cond: Callable[[], bool], timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)
