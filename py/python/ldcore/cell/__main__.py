"""``python -m ldcore.cell run RUN_DIR (--simulate | --left IP --right IP)``, or
``python -m ldcore.cell scripts RUN_DIR --left IP --right IP`` (the URScript parts sent to the
controllers' secondary interfaces, :mod:`ldcore.cell.scripts`).

``run`` executes the programs ``ld-cli run`` wrote into the run folder (``executor/``) exactly
as they are: it never schedules again, so every option the run was made with (``--arms``,
``--centre-band-mm``, the cell, ...) holds. A folder whose files are not the ones of one run,
made for the cell given (``--cell``, default the built-in cell), is refused with one line
naming the file and what differs (exit 2). The flight recorder goes to ``cell_log.mcap`` in
the run folder (an earlier one is kept as ``cell_log.1.mcap``, ``cell_log.2.mcap``, ...).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path

from ldcore.cell import scripts as scripts_runner
from ldcore.cell.controller import Controller
from ldcore.cell.executor import (
    STATE_FILE,
    ArmState,
    Executor,
    Recorder,
    check_controllers,
)
from ldcore.cell.program import RunPrograms, load_run
from ldcore.cell.sim import SimController
from ldcore.errors import LdError
from ldcore.sync import ARMS, Arm


def progress_printer(
    programs: RunPrograms, interactive: bool
) -> Callable[[Mapping[Arm, ArmState]], None]:
    """A progress bar per arm on stderr (when ``interactive``), at most five times a second."""
    totals = {s: len(programs[s].steps) for s in ARMS}
    last = [0.0]

    def show(state: Mapping[Arm, ArmState]) -> None:
        now = time.monotonic()
        if not interactive or now - last[0] < 0.2:
            return
        last[0] = now
        parts = []
        for s in ARMS:
            frac = state[s].step / max(totals[s], 1)
            bar = "#" * int(frac * 20)
            parts.append(f"{s} [{bar:<20}] {state[s].step}/{totals[s]}")
        print("\r" + "  ".join(parts), end="", file=sys.stderr, flush=True)

    return show


LOG_FILE = "cell_log.mcap"


def saved_joints(state_file: Path) -> dict[str, list[float]]:
    """The arms' joints a state file kept from the end of the last attempt (none without)."""
    try:
        q = json.loads(state_file.read_text()).get("actual_q") or {}
    except (OSError, ValueError):
        return {}
    return {s: list(map(float, v)) for s, v in q.items() if s in ARMS and len(v) == 6}


def open_recorder(run_dir: Path, cell: Path | None) -> Recorder | None:
    """The flight recorder ``run_dir/cell_log.mcap`` (``ldcore.CellLog``); an earlier one is
    kept under the next free ``cell_log.<n>.mcap``. A native module without ``CellLog``
    records nothing: the run goes on without the file, saying so on stderr."""
    import ldcore

    cell_log = getattr(ldcore, "CellLog", None)
    if cell_log is None:
        print(
            f"no flight recorder: this build of ldcore has no CellLog, so no {LOG_FILE} is written",
            file=sys.stderr,
        )
        return None
    path = run_dir / LOG_FILE
    if path.exists():
        n = 1
        while (run_dir / f"cell_log.{n}.mcap").exists():
            n += 1
        path.rename(run_dir / f"cell_log.{n}.mcap")
    given = ldcore.Cell.from_file(cell) if cell is not None else None
    log: Recorder = cell_log(path, given)
    return log


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m ldcore.cell")
    sub = ap.add_subparsers(dest="cmd", required=True)
    run = sub.add_parser("run", help="draw a run folder's programs on the cell")
    run.add_argument("run_dir", type=Path)
    run.add_argument("--cell", type=Path, help="cell.toml the run was made with (default built-in)")
    run.add_argument("--simulate", action="store_true", help="simulated controllers")
    run.add_argument("--time-scale", type=float, default=10.0, help="simulation speed-up")
    run.add_argument("--seed", type=int, default=0, help="simulated speed changes")
    run.add_argument("--left", help="left controller IP (ur-rtde)")
    run.add_argument("--right", help="right controller IP (ur-rtde)")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.add_argument("--no-log", action="store_true", help="no flight recorder (cell_log.mcap)")
    scripts = sub.add_parser(
        "scripts",
        help="send the run's URScript parts to both controllers (port 30002) and follow them",
        description=scripts_runner.__doc__.split("\n")[0] if scripts_runner.__doc__ else None,
    )
    scripts_runner.add_arguments(scripts)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)
    if args.cmd == "scripts":
        return scripts_runner.main(args)
    if args.simulate == bool(args.left or args.right) or (
        not args.simulate and not (args.left and args.right)
    ):
        ap.error("give --simulate, or both --left IP and --right IP")
    try:
        programs = load_run(args.run_dir, args.cell)
        controllers: dict[Arm, Controller]
        if args.simulate:
            # the simulated arms stand where the programs start, or where the state file says
            # they stopped (a resume)
            stood = saved_joints(args.run_dir / STATE_FILE)
            controllers = {
                s: SimController(
                    s,
                    time_scale=args.time_scale,
                    seed=args.seed + i,
                    q=list(stood.get(s, programs[s].start_q)),
                )
                for i, s in enumerate(ARMS)
            }
        else:
            from ldcore.cell.ur import UrController

            controllers = {
                "left": UrController("left", args.left),
                "right": UrController("right", args.right),
            }
        check = check_controllers(programs, controllers)
        for s in ARMS:
            c = check[s]
            print(
                f"{s}: {c.model} {c.firmware}, FK of the start {c.fk_difference_mm:.3f} mm"
                " from ours",
                file=sys.stderr,
            )
        recorder = None if args.no_log else open_recorder(args.run_dir, args.cell)
        try:
            ex = Executor(
                programs,
                controllers,
                args.run_dir,
                progress=progress_printer(programs, sys.stderr.isatty()),
                recorder=recorder,
            )
            out = ex.run()
        finally:
            if recorder is not None:
                recorder.close()
    except LdError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if sys.stderr.isatty():
        print(file=sys.stderr)
    steps = {s: len(programs[s].steps) for s in ARMS}
    if args.json:
        summary = {
            "finished": out.finished,
            "fault": out.fault,
            "run_id": programs.run_id,
            "state": {s: out.state[s].to_dict() for s in ARMS},
            "steps": steps,
            "largest_idle_gap_s": out.largest_idle_gap_s,
            "wall_s": out.wall_s,
            "cpu_s": out.cpu_s,
            "state_file": str(args.run_dir / STATE_FILE),
            "recovered": {s: dataclasses.asdict(r) for s, r in out.recovered.items()},
        }
        print(json.dumps(summary))
    else:
        status = "finished" if out.finished else f"stopped: {out.fault}"
        print(
            f"{status}; steps left {out.state['left'].step}/{steps['left']}, right "
            f"{out.state['right'].step}/{steps['right']}; wall {out.wall_s:.1f} s, "
            f"CPU {out.cpu_s:.1f} s; largest idle gap "
            f"{max(out.largest_idle_gap_s.values()) * 1e3:.1f} ms (controller clock)",
        )
        if not out.finished:
            print(
                "clear the stop on the pendant, then run the same command to resume: each arm"
                " goes back along its path to the start of its stretch, one at a time",
                file=sys.stderr,
            )
    return 0 if out.finished else 1


if __name__ == "__main__":
    sys.exit(main())
