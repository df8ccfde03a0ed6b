"""An interpreter of the URScript the project generates, for the fake controllers
(:mod:`support.fake_ur`): it runs a program's own text — its ``ld_sync``, its ``ld_link``
thread and watchdog, its position checks — so the scripts route is tested the way a
controller would run it (as far as a fake can: nothing here has run on URSim).

The subset: ``def``/``thread``/``while``/``if``/``elif``/``else``/``end`` blocks (a statement
per line; ``#`` comments), ``global``/``local`` and plain assignments (also to an element,
``x[i] = v``), ``return``, ``run``/``kill``/``join``, ``halt``, ``enter_critical``/
``exit_critical``, calls with positional and keyword arguments, numbers, strings, ``True``/
``False``, lists, poses ``p[...]``, indexing, ``+ - * / %`` (also element-wise on lists),
comparisons, ``and``/``or``/``not``. Built-ins: strings (``str_cat``, ``to_str``,
``to_num``, ``str_len``), maths (``norm``, ``fabs``, ``sqrt``, ``floor``, ``ceil``,
``length``, ``point_dist``, ``pose_dist``, ``pose_trans``, ``pose_inv``, ``pose_add``,
``pose_sub``), sockets (``socket_open``, ``socket_send_line``, ``socket_send_string``,
``socket_read_ascii_float``, ``socket_close``), ``popup``, ``textmsg``, ``sync``, ``sleep``,
motion (``movej``, ``movel``, ``stopj``, ``stopl``, ``get_inverse_kin``,
``get_actual_joint_positions``, ``get_actual_tcp_pose``, ``get_target_joint_positions``,
``is_steady``) and set-up (``set_tcp``, ``set_payload``, ``set_target_payload``,
``set_tool_digital_out``, ``set_standard_digital_out``).

Semantics as UR's manual gives them where it does (``socket_read_ascii_float`` returns
``[count, values...]``, ``[0, nan, ...]`` on a failed read or a timeout; ``socket_send_line``
returns whether it sent; ``socket_open`` gives up after 2 s; ``to_str`` writes floats with
6 decimals); a variable a function or thread assigns that exists at program level is the
program's (the globals of the generated programs), any other is local. A socket read or
written by a thread other than the one that opened it is noted (``Program.shared_sockets``:
UR's own programs give each thread its own socket). Before it runs, a
program is checked as a controller compiles it: every function it calls must be a built-in or
one of its own, else it does not start (:class:`CompileError`)."""

from __future__ import annotations

import math
import re
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


class CompileError(Exception):
    """The program cannot be compiled (a syntax error, an unknown function); ``line``."""

    def __init__(self, line: int, message: str) -> None:
        super().__init__(f"line {line}: {message}")
        self.line = line


class RuntimeFault(Exception):
    """A runtime exception: the program stops (as a controller's "runtime exception")."""


class Stopped(BaseException):
    """The program (or this thread) was stopped: halt, kill, stop, a new program."""


class Pose(list[float]):
    """A pose value ``p[x, y, z, rx, ry, rz]``."""


class Machine(Protocol):
    """What the interpreter drives: one arm's controller (:class:`support.fake_ur.FakeArm`)."""

    source_ip: str

    def checkpoint(self) -> None:
        """Called before every statement: raises :class:`Stopped` if the program was
        stopped, blocks while it is paused (a protective stop)."""
        ...

    def movej(self, q: list[float], a: float, v: float, r: float, line: int) -> None: ...
    def movel(self, pose: list[float], a: float, v: float, r: float, line: int) -> None: ...
    def stop_motion(self, a: float) -> None: ...
    def ik(self, pose: list[float], qnear: list[float] | None) -> list[float]: ...
    def actual_q(self) -> list[float]: ...
    def actual_tcp(self) -> list[float]: ...
    def set_tcp(self, pose: list[float]) -> None: ...
    def set_payload(self, mass: float, cog: list[float] | None) -> None: ...
    def set_digital_out(self, n: int, value: bool, tool: bool) -> None: ...
    def sleep(self, t_s: float) -> None: ...
    def frame(self) -> None:
        """``sync()``: the rest of this 2 ms frame."""
        ...

    def popup(self, text: str, title: str, error: bool, warning: bool) -> None: ...
    def textmsg(self, text: str) -> None: ...


# ---- lexer ----

_TOKEN = re.compile(
    r"\s*(?:(?P<num>\d+\.\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|\d+(?:[eE][-+]?\d+)?)"
    r'|(?P<str>"[^"]*"|\'[^\']*\')'
    r"|(?P<pose>p\[)"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<op>==|!=|<=|>=|[-+*/%<>=()\[\],:]))"
)


def tokens(text: str, line: int) -> list[tuple[str, str]]:
    """The tokens of one line (without its comment): (kind, text)."""
    out: list[tuple[str, str]] = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise CompileError(line, f"cannot read {text[pos : pos + 20]!r}")
        kind = m.lastgroup
        assert kind is not None
        out.append((kind, m.group(kind)))
        pos = m.end()
    return out


def strip_comment(text: str) -> str:
    """``text`` up to a ``#`` that is not inside a string."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return text[:i]
    return text


# ---- parser: statements and expressions as tuples ----

Expr = tuple[Any, ...]


@dataclass
class Block:
    """A ``def`` or ``thread``: its parameters and body."""

    name: str
    params: list[tuple[str, Expr | None]]
    body: list[Stmt]
    thread: bool
    line: int


@dataclass
class Stmt:
    kind: str
    line: int
    args: tuple[Any, ...] = ()
    body: list[Stmt] = field(default_factory=list)
    orelse: list[Stmt] = field(default_factory=list)


class _Parser:
    def __init__(self, toks: list[tuple[str, str]], line: int) -> None:
        self.toks, self.i, self.line = toks, 0, line

    def peek(self, k: int = 0) -> tuple[str, str] | None:
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else None

    def take(self, text: str | None = None) -> tuple[str, str]:
        t = self.peek()
        if t is None or (text is not None and t[1] != text):
            raise CompileError(self.line, f"expected {text or 'more'}, got {t[1] if t else 'end'}")
        self.i += 1
        return t

    def at(self, text: str) -> bool:
        t = self.peek()
        return t is not None and t[1] == text and t[0] in ("op", "name")

    def done(self) -> bool:
        return self.i >= len(self.toks)

    def expr(self) -> Expr:
        return self.binary(0)

    LEVELS: tuple[tuple[str, ...], ...] = (
        ("or",),
        ("and",),
        ("not",),
        ("==", "!=", "<", "<=", ">", ">="),
        ("+", "-"),
        ("*", "/", "%"),
    )
    """Operators from the loosest binding to the tightest."""

    def binary(self, level: int) -> Expr:
        if level == len(self.LEVELS):
            return self.unary()
        ops = self.LEVELS[level]
        if ops == ("not",):
            if self.at("not"):
                self.take()
                return ("not", self.binary(level))
            return self.binary(level + 1)
        left = self.binary(level + 1)
        while (t := self.peek()) is not None and t[1] in ops and t[0] in ("op", "name"):
            self.take()
            right = self.binary(level + 1)
            left = (t[1], left, right) if t[1] in ("and", "or") else ("bin", t[1], left, right)
        return left

    def unary(self) -> Expr:
        if self.at("-"):
            self.take()
            return ("neg", self.unary())
        if self.at("+"):
            self.take()
            return self.unary()
        return self.postfix()

    def postfix(self) -> Expr:
        e = self.atom()
        while True:
            if self.at("("):
                self.take()
                args, kwargs = self.call_args()
                e = ("call", e, args, kwargs)
            elif self.at("["):
                self.take()
                idx = self.expr()
                self.take("]")
                e = ("index", e, idx)
            else:
                return e

    def call_args(self) -> tuple[list[Expr], dict[str, Expr]]:
        args: list[Expr] = []
        kwargs: dict[str, Expr] = {}
        while not self.at(")"):
            nxt = self.peek(1)
            t = self.peek()
            if t and t[0] == "name" and nxt and nxt[1] == "=":
                self.take()
                self.take("=")
                kwargs[t[1]] = self.expr()
            else:
                args.append(self.expr())
            if not self.at(")"):
                self.take(",")
        self.take(")")
        return args, kwargs

    def items(self, close: str) -> list[Expr]:
        out: list[Expr] = []
        while not self.at(close):
            out.append(self.expr())
            if not self.at(close):
                self.take(",")
        self.take(close)
        return out

    def atom(self) -> Expr:
        kind, text = self.take()
        if kind == "num":
            is_int = re.fullmatch(r"\d+", text) is not None
            return ("const", int(text) if is_int else float(text))
        if kind == "str":
            return ("const", text[1:-1])
        if kind == "pose":
            return ("pose", self.items("]"))
        if kind == "name":
            if text in ("True", "False"):
                return ("const", text == "True")
            return ("name", text)
        if text == "(":
            e = self.expr()
            self.take(")")
            return e
        if text == "[":
            return ("list", self.items("]"))
        raise CompileError(self.line, f"unexpected {text!r}")


def _header(p: _Parser) -> Expr:
    e = p.expr()
    p.take(":")
    if not p.done():
        raise CompileError(p.line, "text after ':'")
    return e


def parse(text: str) -> Block:
    """The program in ``text``: one ``def`` from column 1 to an ``end`` in column 1."""
    lines = text.split("\n")
    while lines and not strip_comment(lines[-1]).strip():
        lines.pop()
    first = next((k for k, ln in enumerate(lines) if strip_comment(ln).strip()), None)
    if first is None:
        raise CompileError(1, "an empty program")
    if not lines[first].startswith("def "):
        raise CompileError(first + 1, "a program starts with 'def' in column 1")
    if lines[-1].rstrip() != "end":
        raise CompileError(len(lines), "a program ends with 'end' in column 1")
    for k in range(first + 1, len(lines) - 1):
        if lines[k].strip() and not lines[k][:1].isspace():
            raise CompileError(k + 1, "every line but the first and the last is indented")
    stmts, k, _ = _block(lines, first, len(lines), top=True)
    if k != len(lines) or len(stmts) != 1 or stmts[0].kind != "def":
        raise CompileError(first + 1, "not one def ... end")
    block: Block = stmts[0].args[0]
    return block


def _block(
    lines: list[str], k: int, stop: int, enders: tuple[str, ...] = (), top: bool = False
) -> tuple[list[Stmt], int, _Parser | None]:
    """Statements from line ``k`` until an ``end`` (or one of ``enders``): (statements, the
    index of the line after the block's last line, the parser of an ender's line)."""
    out: list[Stmt] = []
    while k < stop:
        n = k + 1
        raw = strip_comment(lines[k]).strip()
        k += 1
        if not raw:
            continue
        p = _Parser(tokens(raw, n), n)
        head = p.peek()
        assert head is not None
        word = head[1] if head[0] == "name" else ""
        if word == "end" and len(p.toks) == 1:
            return out, k, None
        if word in enders:
            return out, k, p
        if word in ("def", "thread"):
            p.take()
            name = p.take()[1]
            p.take("(")
            params: list[tuple[str, Expr | None]] = []
            while not p.at(")"):
                pname = p.take()[1]
                default = None
                if p.at("="):
                    p.take()
                    default = p.expr()
                params.append((pname, default))
                if not p.at(")"):
                    p.take(",")
            p.take(")")
            p.take(":")
            body, k, _ = _block(lines, k, stop)
            out.append(Stmt("def", n, (Block(name, params, body, word == "thread", n),)))
            continue
        if word == "while":
            p.take()
            cond = _header(p)
            body, k, _ = _block(lines, k, stop)
            out.append(Stmt("while", n, (cond,), body))
            continue
        if word == "if":
            p.take()
            k, stmt = _if(lines, k, stop, _header(p), n)
            out.append(stmt)
            continue
        if word in ("global", "local"):
            p.take()
            name = p.take()[1]
            p.take("=")
            out.append(Stmt(word, n, (name, p.expr())))
        elif word == "return":
            p.take()
            out.append(Stmt("return", n, (None if p.done() else p.expr(),)))
        elif word in ("halt", "enter_critical", "exit_critical") and len(p.toks) == 1:
            out.append(Stmt(word, n))
            p.take()
        elif word in ("kill", "join"):
            p.take()
            out.append(Stmt(word, n, (p.expr(),)))
        else:
            target = p.expr()
            if p.at("="):
                p.take()
                if p.at("run"):
                    p.take()
                    out.append(Stmt("run", n, (target, p.expr())))
                else:
                    out.append(Stmt("assign", n, (target, p.expr())))
            else:
                out.append(Stmt("expr", n, (target,)))
        if not p.done():
            raise CompileError(n, f"text after the statement: {p.toks[p.i][1]!r}")
    if top:
        return out, k, None
    raise CompileError(stop, "a block without its 'end'")


def _if(lines: list[str], k: int, stop: int, cond: Expr, n: int) -> tuple[int, Stmt]:
    body, k, ender = _block(lines, k, stop, ("elif", "else"))
    stmt = Stmt("if", n, (cond,), body)
    if ender is not None and ender.take()[1] == "elif":
        k, sub = _if(lines, k, stop, _header(ender), ender.line)
        stmt.orelse = [sub]
    elif ender is not None:
        ender.take(":")
        stmt.orelse, k, _ = _block(lines, k, stop)
    return k, stmt


# ---- interpreter ----


class _Return(Exception):
    def __init__(self, value: Any) -> None:
        self.value = value


@dataclass
class ThreadHandle:
    """What ``run`` returns: the thread, and whether it was killed."""

    thread: threading.Thread
    killed: threading.Event = field(default_factory=threading.Event)


class Program:
    """One program running on a :class:`Machine`: its main thread and the threads it runs,
    its sockets, its globals. ``outcome`` says how it ended: ``"ended"`` (its last
    statement), ``"halted"`` (``halt``), ``"stopped"`` (from outside), or ``"error: ..."``."""

    def __init__(self, text: str, machine: Machine) -> None:
        self.main = parse(text)
        self.machine = machine
        self.name = self.main.name
        self.globals: dict[str, Any] = {}
        self.functions: dict[str, Block] = {}
        self.sockets: dict[str, _Socket] = {}
        self.shared_sockets: list[str] = []
        """Sockets read or written by a thread other than the one that opened them."""
        self.outcome: str | None = None
        self.ended_at: float | None = None
        """When it stopped (``time.monotonic()``)."""
        self.stopped = threading.Event()
        self.critical = threading.RLock()
        self._threads: list[ThreadHandle] = []
        self._lock = threading.Lock()
        self._local = threading.local()
        self._compile()

    # -- the compile check: every called name is known
    def _compile(self) -> None:
        defined = set()

        def defs(stmts: list[Stmt]) -> None:
            for s in stmts:
                if s.kind == "def":
                    defined.add(s.args[0].name)
                    defs(s.args[0].body)
                defs(s.body)
                defs(s.orelse)

        defs(self.main.body)

        def calls(e: Any, line: int) -> None:
            if isinstance(e, tuple) and e:
                if e[0] == "call" and e[1][0] == "name":
                    name = e[1][1]
                    if name not in defined and name not in BUILTINS:
                        raise CompileError(line, f"compile_error_name_not_found:{name}:")
                for x in e[1:]:
                    calls(x, line)
            elif isinstance(e, list | dict):
                for x in e.values() if isinstance(e, dict) else e:
                    calls(x, line)

        def walk(stmts: list[Stmt]) -> None:
            for s in stmts:
                if s.kind == "def":
                    walk(s.args[0].body)
                else:
                    for a in s.args:
                        calls(a, s.line)
                walk(s.body)
                walk(s.orelse)

        walk(self.main.body)

    # -- running
    def start(self) -> None:
        t = threading.Thread(target=self._run_main, name=f"urscript {self.name}", daemon=True)
        self._main_thread = t
        t.start()

    def _run_main(self) -> None:
        self._local.handle = None
        self._local.frame = None
        try:
            self._exec(self.main.body, None)
            self._end("ended")
        except Stopped:
            self._end(self.outcome or "stopped")
        except (RuntimeFault, CompileError, TypeError, ValueError, KeyError, IndexError) as e:
            self._end(f"error: {e}")

    def _end(self, outcome: str) -> None:
        with self._lock:
            if self.outcome is None:
                self.outcome, self.ended_at = outcome, time.monotonic()
        self.stopped.set()
        for h in self._threads:
            h.killed.set()
        for s in list(self.sockets.values()):
            s.close()

    def stop(self, outcome: str = "stopped") -> None:
        """Stops every thread of the program (from outside)."""
        self._end(outcome)

    def join(self, timeout: float | None = None) -> None:
        self._main_thread.join(timeout)

    def check(self) -> None:
        """Raises :class:`Stopped` if the program or this thread was stopped."""
        if self.stopped.is_set():
            raise Stopped
        h: ThreadHandle | None = getattr(self._local, "handle", None)
        if h is not None and h.killed.is_set():
            raise Stopped

    def interrupted(self) -> bool:
        h: ThreadHandle | None = getattr(self._local, "handle", None)
        return self.stopped.is_set() or (h is not None and h.killed.is_set())

    def _exec(self, stmts: list[Stmt], frame: dict[str, Any] | None) -> None:
        for s in stmts:
            self.check()
            self.machine.checkpoint()
            self._local.line = s.line
            self._stmt(s, frame)

    def _stmt(self, s: Stmt, frame: dict[str, Any] | None) -> None:
        k = s.kind
        if k == "def":
            block: Block = s.args[0]
            self.functions[block.name] = block
        elif k == "expr":
            self._eval(s.args[0], frame)
        elif k == "assign":
            self._assign(s.args[0], self._eval(s.args[1], frame), frame)
        elif k == "global":
            self.globals[s.args[0]] = self._eval(s.args[1], frame)
        elif k == "local":
            (frame if frame is not None else self.globals)[s.args[0]] = self._eval(s.args[1], frame)
        elif k == "while":
            while self._truth(self._eval(s.args[0], frame)):
                self._exec(s.body, frame)
                self.check()
        elif k == "if":
            if self._truth(self._eval(s.args[0], frame)):
                self._exec(s.body, frame)
            else:
                self._exec(s.orelse, frame)
        elif k == "return":
            raise _Return(None if s.args[0] is None else self._eval(s.args[0], frame))
        elif k == "halt":
            self.stop("halted")
            raise Stopped
        elif k == "run":
            self._assign(s.args[0], self._run_thread(s.args[1], frame), frame)
        elif k == "kill":
            h = self._eval(s.args[0], frame)
            if not isinstance(h, ThreadHandle):
                raise RuntimeFault(f"line {s.line}: kill of {h!r}")
            h.killed.set()
        elif k == "join":
            h = self._eval(s.args[0], frame)
            while h.thread.is_alive():
                self.check()
                h.thread.join(0.01)
        elif k == "enter_critical":
            self.critical.acquire()
        elif k == "exit_critical":
            self.critical.release()
        else:
            raise RuntimeFault(f"line {s.line}: {k} is not supported")

    def _run_thread(self, call: Expr, frame: dict[str, Any] | None) -> ThreadHandle:
        if call[0] != "call" or call[1][0] != "name" or call[1][1] not in self.functions:
            raise RuntimeFault(f"run of {call!r}")
        block = self.functions[call[1][1]]
        if not block.thread:
            raise RuntimeFault(f"run of {block.name}, which is not a thread")
        t = threading.Thread(target=lambda: None)
        handle = ThreadHandle(t)

        def body() -> None:
            self._local.handle = handle
            try:
                self._exec(block.body, {})
            except Stopped:
                pass
            except (RuntimeFault, TypeError, ValueError, KeyError, IndexError) as e:
                self.stop(f"error: thread {block.name}: {e}")

        handle.thread = threading.Thread(target=body, name=f"urscript {block.name}", daemon=True)
        self._threads.append(handle)
        handle.thread.start()
        return handle

    def _assign(self, target: Expr, value: Any, frame: dict[str, Any] | None) -> None:
        if target[0] == "name":
            name = target[1]
            if frame is None or (name not in frame and name in self.globals):
                self.globals[name] = value
            else:
                frame[name] = value
        elif target[0] == "index":
            seq = self._eval(target[1], frame)
            seq[int(self._eval(target[2], frame))] = value
        else:
            raise RuntimeFault(f"cannot assign to {target!r}")

    @staticmethod
    def _truth(v: Any) -> bool:
        if isinstance(v, bool):
            return v
        if isinstance(v, int | float):
            return v != 0
        raise RuntimeFault(f"{v!r} is not a condition")

    def _eval(self, e: Expr, frame: dict[str, Any] | None) -> Any:
        op = e[0]
        if op == "const":
            return e[1]
        if op == "name":
            name = e[1]
            if frame is not None and name in frame:
                return frame[name]
            if name in self.globals:
                return self.globals[name]
            raise RuntimeFault(f"line {self._local.line}: {name} is not defined")
        if op == "list":
            return [self._eval(x, frame) for x in e[1]]
        if op == "pose":
            vals = [float(self._eval(x, frame)) for x in e[1]]
            if len(vals) != 6:
                raise RuntimeFault(f"a pose of {len(vals)} values")
            return Pose(vals)
        if op == "index":
            seq = self._eval(e[1], frame)
            return seq[int(self._eval(e[2], frame))]
        if op == "neg":
            v = self._eval(e[1], frame)
            return [-x for x in v] if isinstance(v, list) else -v
        if op == "not":
            return not self._truth(self._eval(e[1], frame))
        if op == "and":
            return self._truth(self._eval(e[1], frame)) and self._truth(self._eval(e[2], frame))
        if op == "or":
            return self._truth(self._eval(e[1], frame)) or self._truth(self._eval(e[2], frame))
        if op == "bin":
            return _binary(e[1], self._eval(e[2], frame), self._eval(e[3], frame))
        if op == "call":
            args = [self._eval(a, frame) for a in e[2]]
            kwargs = {k: self._eval(v, frame) for k, v in e[3].items()}
            return self._call(e[1][1], args, kwargs)
        raise RuntimeFault(f"cannot evaluate {op}")

    def _call(self, name: str, args: list[Any], kwargs: dict[str, Any]) -> Any:
        block = self.functions.get(name)
        if block is not None and not block.thread:
            local: dict[str, Any] = {}
            for k, (pname, default) in enumerate(block.params):
                if k < len(args):
                    local[pname] = args[k]
                elif pname in kwargs:
                    local[pname] = kwargs[pname]
                elif default is not None:
                    local[pname] = self._eval(default, None)
                else:
                    raise RuntimeFault(f"{name}: no value for {pname}")
            try:
                self._exec(block.body, local)
            except _Return as r:
                return r.value
            return None
        fn = BUILTINS.get(name)
        if fn is None:
            raise RuntimeFault(f"{name} is not defined")
        return fn(self, *args, **kwargs)

    @property
    def line(self) -> int:
        return int(getattr(self._local, "line", 0))


def _binary(op: str, a: Any, b: Any) -> Any:
    if isinstance(a, list) or isinstance(b, list):
        if op in ("+", "-", "*", "/") and isinstance(a, list) and isinstance(b, list):
            if len(a) != len(b):
                raise RuntimeFault(f"lists of {len(a)} and {len(b)} values")
            return [_binary(op, x, y) for x, y in zip(a, b, strict=True)]
        if op in ("*", "/") and isinstance(a, list):
            return [_binary(op, x, b) for x in a]
        if op == "*" and isinstance(b, list):
            return [a * y for y in b]
        if op in ("==", "!="):
            return (list(a) == list(b)) == (op == "==")
        raise RuntimeFault(f"{op} of lists")
    if isinstance(a, str) or isinstance(b, str):
        if op in ("==", "!="):
            return (a == b) == (op == "==")
        raise RuntimeFault(f"{op} of strings (str_cat joins them)")
    match op:
        case "+":
            return a + b
        case "-":
            return a - b
        case "*":
            return a * b
        case "/":
            if isinstance(a, int) and isinstance(b, int) and not isinstance(a, bool):
                return a // b if b and a % b == 0 else a / b
            return a / b
        case "%":
            return a % b
        case "==":
            return a == b
        case "!=":
            return a != b
        case "<":
            return a < b
        case "<=":
            return a <= b
        case ">":
            return a > b
        case ">=":
            return a >= b
    raise RuntimeFault(f"operator {op}")


# ---- sockets ----


class _Socket:
    """A named socket of a program: ASCII lines out, ``(a, b, ...)`` numbers in."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.buf = b""
        self.closed = False
        self.lock = threading.Lock()
        self.owner = threading.get_ident()
        """The thread that opened it: UR's own programs read and write a socket from one
        thread (external_control.urscript gives each thread its own)."""

    def send(self, data: bytes) -> bool:
        if self.closed:
            return False
        try:
            self.sock.sendall(data)
            return True
        except OSError:
            return False

    def read_floats(self, n: int, timeout_s: float, program: Program) -> list[float]:
        """``[count, values...]``, or ``[0, nan, ...]`` after a failed read or a timeout."""
        fail = [0.0] + [math.nan] * n
        deadline = None if timeout_s <= 0 else time.monotonic() + timeout_s
        while True:
            m = re.search(rb"\(([^()]*)\)", self.buf)
            if m is not None:
                self.buf = self.buf[m.end() :]
                try:
                    vals = [float(x) for x in m.group(1).split(b",")][:n]
                except ValueError:
                    return fail
                return [float(len(vals)), *vals]
            if self.closed or program.interrupted():
                return fail
            left = 0.05 if deadline is None else min(0.05, deadline - time.monotonic())
            if left <= 0:
                return fail
            try:
                self.sock.settimeout(left)
                data = self.sock.recv(4096)
            except TimeoutError:
                continue
            except OSError:
                self.closed = True
                return fail
            if not data:
                self.closed = True
                return fail
            self.buf += data

    def close(self) -> None:
        self.closed = True
        try:
            self.sock.close()
        except OSError:
            pass


# ---- built-ins ----


def to_str(v: Any) -> str:
    """URScript's ``to_str``: floats with 6 decimals."""
    if isinstance(v, bool):
        return "True" if v else "False"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6f}"
    if isinstance(v, Pose):
        return "p[" + ", ".join(to_str(x) for x in v) + "]"
    if isinstance(v, list):
        return "[" + ", ".join(to_str(x) for x in v) + "]"
    return str(v)


def _socket_open(prog: Program, address: str, port: int, name: str = "socket_0") -> bool:
    old = prog.sockets.pop(name, None)
    if old is not None:
        old.close()
    try:
        sock = socket.create_connection(
            (address, int(port)), timeout=2.0, source_address=(prog.machine.source_ip, 0)
        )
    except OSError:
        return False
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    prog.sockets[name] = _Socket(sock)
    return True


def _sock(prog: Program, name: str) -> _Socket | None:
    s = prog.sockets.get(name)
    if s is not None:
        _owned(prog, name, s)
    return None if s is None or s.closed else s


def _owned(prog: Program, name: str, s: _Socket) -> None:
    """Notes a socket used by a thread other than the one that opened it."""
    if threading.get_ident() != s.owner and name not in prog.shared_sockets:
        prog.shared_sockets.append(name)


def _send_line(prog: Program, text: Any, name: str = "socket_0") -> bool:
    s = _sock(prog, name)
    return s is not None and s.send(to_str(text).encode("ascii") + b"\n")


def _send_string(prog: Program, text: Any, name: str = "socket_0") -> bool:
    s = _sock(prog, name)
    return s is not None and s.send(to_str(text).encode("ascii"))


def _read_ascii_float(
    prog: Program, number: int, socket_name: str = "socket_0", timeout: float = 2.0
) -> list[float]:
    s = prog.sockets.get(socket_name)
    if s is None:
        return [0.0] + [math.nan] * int(number)
    _owned(prog, socket_name, s)
    return s.read_floats(int(number), float(timeout), prog)


def _socket_close(prog: Program, name: str = "socket_0") -> None:
    s = prog.sockets.pop(name, None)
    if s is not None:
        s.close()


def _popup(
    prog: Program,
    s: Any,
    title: str = "Popup",
    warning: bool = False,
    error: bool = False,
    blocking: bool = False,
) -> None:
    prog.machine.popup(to_str(s), to_str(title), bool(error), bool(warning))
    if blocking:  # suspended until "continue" is pressed: nobody presses it here
        while True:
            prog.check()
            prog.machine.sleep(0.1)


def _joints(v: Any) -> list[float]:
    if not isinstance(v, list) or len(v) != 6:
        raise RuntimeFault(f"expected 6 joint positions, got {v!r}")
    return [float(x) for x in v]


def _movej(
    prog: Program,
    q: Any,
    a: float = 1.4,
    v: float = 1.05,
    t: float = 0,
    r: float = 0,
) -> None:
    target = prog.machine.ik(list(q), None) if isinstance(q, Pose) else _joints(q)
    prog.machine.movej(target, float(a), float(v), float(r), prog.line)


def _movel(
    prog: Program, pose: Any, a: float = 1.2, v: float = 0.25, t: float = 0, r: float = 0
) -> None:
    if not isinstance(pose, Pose):
        raise RuntimeFault(f"movel of joint positions {pose!r} (forward kinematics not modelled)")
    prog.machine.movel(list(pose), float(a), float(v), float(r), prog.line)


def _ik(prog: Program, pose: Any, qnear: Any = None, **_: Any) -> list[float]:
    if not isinstance(pose, Pose):
        raise RuntimeFault(f"get_inverse_kin of {pose!r}")
    return prog.machine.ik(list(pose), None if qnear is None else _joints(qnear))


def _norm(_prog: Program, v: Any) -> float:
    if isinstance(v, list):
        return float(math.sqrt(sum(float(x) ** 2 for x in v)))
    return float(abs(v))


def _pose_matrix(p: list[float]) -> np.ndarray:
    from ldcore.cell.sim import pose_matrix

    return pose_matrix(p)


def _matrix_pose(t: np.ndarray) -> Pose:
    from ldcore.cell.sim import matrix_pose

    return Pose(matrix_pose(t))


def _sleep(prog: Program, t: float) -> None:
    prog.machine.sleep(float(t))


BUILTINS: dict[str, Callable[..., Any]] = {
    "str_cat": lambda _p, a, b: to_str(a) + to_str(b),
    "to_str": lambda _p, v: to_str(v),
    "to_num": lambda _p, s: float(s) if "." in s or "e" in s else int(s),
    "str_len": lambda _p, s: len(s),
    "norm": _norm,
    "fabs": lambda _p, x: abs(float(x)),
    "sqrt": lambda _p, x: math.sqrt(x),
    "floor": lambda _p, x: math.floor(x),
    "ceil": lambda _p, x: math.ceil(x),
    "length": lambda _p, v: len(v),
    "get_list_length": lambda _p, v: len(v),
    "point_dist": lambda _p, a, b: math.dist(a[:3], b[:3]),
    "pose_dist": lambda _p, a, b: math.dist(a[:3], b[:3]),
    "pose_trans": lambda _p, a, b: _matrix_pose(_pose_matrix(a) @ _pose_matrix(b)),
    "pose_inv": lambda _p, a: _matrix_pose(np.linalg.inv(_pose_matrix(a))),
    "pose_add": lambda _p, a, b: Pose(
        [x + y for x, y in zip(a[:3], b[:3], strict=True)]
        + list(_matrix_pose(_pose_matrix(b) @ _pose_matrix(a))[3:])
    ),  # fmt: skip
    "pose_sub": lambda _p, a, b: Pose([x - y for x, y in zip(a, b, strict=True)]),
    "socket_open": _socket_open,
    "socket_send_line": _send_line,
    "socket_send_string": _send_string,
    "socket_read_ascii_float": _read_ascii_float,
    "socket_close": _socket_close,
    "popup": _popup,
    "textmsg": lambda p, a, b="": p.machine.textmsg(to_str(a) + to_str(b)),
    "sync": lambda p: p.machine.frame(),
    "sleep": _sleep,
    "movej": _movej,
    "movel": _movel,
    "stopj": lambda p, a=1.0: p.machine.stop_motion(float(a)),
    "stopl": lambda p, a=1.0: p.machine.stop_motion(float(a)),
    "get_inverse_kin": _ik,
    "get_actual_joint_positions": lambda p: p.machine.actual_q(),
    "get_target_joint_positions": lambda p: p.machine.actual_q(),
    "get_actual_tcp_pose": lambda p: Pose(p.machine.actual_tcp()),
    "is_steady": lambda _p: True,
    "set_tcp": lambda p, pose: p.machine.set_tcp(list(pose)),
    "set_payload": lambda p, m, cog=None: p.machine.set_payload(float(m), cog),
    "set_target_payload": lambda p, m, cog, inertia=None, transition_time=0: p.machine.set_payload(
        float(m), cog
    ),
    "set_tool_digital_out": lambda p, n, b: p.machine.set_digital_out(int(n), bool(b), True),
    "set_standard_digital_out": lambda p, n, b: p.machine.set_digital_out(int(n), bool(b), False),
}
"""Each built-in by name: called with the program, then the URScript arguments."""
