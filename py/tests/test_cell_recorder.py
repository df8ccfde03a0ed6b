"""ldcore.cell's flight recorder as the executor feeds it: both arms' sampled joints and TCP
at 125 Hz of the controllers' clock (TCP by forward kinematics of the joints), their robot,
safety and program state when it changes, and every step, window release and fault as an
event; a simulated run's ``cell_log.mcap`` (through ``ldcore.CellLog``), the one before it
kept; and ``python -m ldcore.cell run`` with a native module that has no ``CellLog`` goes on
without ``cell_log.mcap``, saying so. Simulated controllers, an in-memory recorder."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import ldcore
import numpy as np
import pytest
from ldcore.cell import (
    Done,
    Executor,
    Faults,
    Grip,
    Movej,
    Movel,
    RunPrograms,
    Wait,
    check_controllers,
)
from ldcore.cell import __main__ as cell_main
from ldcore.cell.controller import Sample
from ldcore.cell.sim import SAMPLE_HZ, SimController, ur5e_fk
from ldcore.sync import ARMS
from support.cli import run_cli_ok
from support.native import hide_native
from support.scenes import astronaut_plan
from support.sim import sim_pair


class MemoryRecorder:
    """Keeps what the executor records (the calls of ``ldcore.CellLog``)."""

    def __init__(self) -> None:
        self.joints: dict[str, list[tuple[float, tuple[float, ...]]]] = {s: [] for s in ARMS}
        self.tcps: dict[str, list[tuple[float, tuple[float, ...]]]] = {s: [] for s in ARMS}
        self.states: dict[str, list[tuple[str, str, str]]] = {s: [] for s in ARMS}
        self.events: list[tuple[float, str]] = []
        self.closed = False

    def joint_state(
        self, side: str, t_s: float, q: Sequence[float], qd: Sequence[float] | None = None
    ) -> None:
        self.joints[side].append((t_s, tuple(q)))

    def tcp(self, side: str, t_s: float, pose: Sequence[float]) -> None:
        self.tcps[side].append((t_s, tuple(pose)))

    def state(
        self, side: str, t_s: float, robot_mode: str, safety_status: str, program_state: str
    ) -> None:
        self.states[side].append((robot_mode, safety_status, program_state))

    def event(self, t_s: float, text: str) -> None:
        self.events.append((t_s, text))

    def close(self) -> None:
        self.closed = True


@pytest.fixture(scope="module")
def plan() -> ldcore.Plan:
    return astronaut_plan(8, n=24, k=3, seed=1)


@pytest.fixture(scope="module")
def programs(plan: ldcore.Plan) -> RunPrograms:
    sched = ldcore.schedule(plan)
    return RunPrograms.from_dicts({side: sched.program(side) for side in ARMS})


def test_the_recorder_gets_every_arms_samples_steps_and_releases(
    programs: RunPrograms, tmp_path: Path
) -> None:
    sims = sim_pair(5, programs)
    check_controllers(programs, sims)
    rec = MemoryRecorder()
    out = Executor(programs, sims, tmp_path, recorder=rec).run()
    assert out.finished, out.fault
    texts = [text for _t, text in rec.events]
    assert texts[0] == "both arms start" and texts[-1] == "both programs finished", texts[:3]
    for side in ARMS:
        t = np.array([t for t, _q in rec.joints[side]])
        assert len(t) > 100 and np.all(np.diff(t) > 0), side
        assert np.max(np.diff(t)) <= sims[side].sample_period_s + 1e-6, "a gap in the samples"
        assert [t for t, _p in rec.tcps[side]] == list(t), side
        tcp = programs[side].tcp
        for (_t, q), (_t2, pose) in list(zip(rec.joints[side], rec.tcps[side], strict=True))[::50]:
            assert np.allclose(pose, ur5e_fk(q, tcp), atol=1e-9), side
        assert np.allclose(rec.joints[side][-1][1], sims[side].actual_q(), atol=1e-9), side
        assert rec.states[side] == [("RUNNING", "NORMAL", "PLAYING")], rec.states[side]
        steps = programs[side].steps
        moves = [k for k, s in enumerate(steps) if isinstance(s, Movej | Movel | Grip)]
        logged = [int(x.split()[2][:-1]) for x in texts if x.startswith(f"{side} step ")]
        assert logged == moves, side
        dones = [f"{side} done: {s.windows} windows" for s in steps if isinstance(s, Done)]
        assert [x for x in texts if x.startswith(f"{side} done:")] == dones, side
        waits = [s for s in steps if isinstance(s, Wait)]
        released = [x for x in texts if x.startswith(f"{side} released:")]
        assert len(released) == len(waits) and all(
            x.endswith(f">= {w.need}") for x, w in zip(released, waits, strict=True)
        ), side


def test_the_recorder_gets_a_fault_and_the_stopped_arms_safety_status(
    programs: RunPrograms, tmp_path: Path
) -> None:
    sims = sim_pair(6, programs, right=Faults(protective_stop_at=3))
    check_controllers(programs, sims)
    rec = MemoryRecorder()
    out = Executor(programs, sims, tmp_path, recorder=rec).run()
    assert out.fault is not None and out.fault.startswith("protective stop: right")
    faults = [text for _t, text in rec.events if text.startswith("FAULT: ")]
    assert faults == [f"FAULT: {out.fault}"]
    assert rec.states["right"][-1] == ("RUNNING", "PROTECTIVE_STOP", "PAUSED"), rec.states
    assert rec.states["left"] == [("RUNNING", "NORMAL", "PLAYING")]


def test_the_recorder_waits_for_the_stopped_arms_first_sample_after_the_end(
    programs: RunPrograms, tmp_path: Path
) -> None:
    # the stream gives nothing new for a while after the stop (a controller streams at its own
    # rate): the recorder still gets the stopped state, from the first sample after the end
    sims = sim_pair(6, programs, right=Faults(protective_stop_at=3))
    check_controllers(programs, sims)
    right, held = sims["right"], [0]
    stream = right.samples

    def late() -> list[Sample]:
        if right._stopped and held[0] < 40:
            held[0] += 1
            return []
        return stream()

    right.samples = late  # type: ignore[method-assign]
    rec = MemoryRecorder()
    out = Executor(programs, sims, tmp_path, recorder=rec).run()
    assert out.fault is not None and held[0] == 40
    assert rec.states["right"][-1] == ("RUNNING", "PROTECTIVE_STOP", "PAUSED"), rec.states


def test_a_run_without_cell_log_in_the_native_module_goes_on_without_the_file(
    plan: ldcore.Plan,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    plan.to_mcap(tmp_path / "plan.mcap")
    folder = tmp_path / "run"
    run_cli_ok("run", str(tmp_path / "plan.mcap"), "-o", str(folder))
    hide_native(monkeypatch, "CellLog")
    code = cell_main.main(["run", str(folder), "--simulate", "--time-scale", "400"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert (
        "no flight recorder: this build of ldcore has no CellLog, so no cell_log.mcap is written"
        in err.splitlines()
    ), err
    assert not (folder / cell_main.LOG_FILE).exists()


def test_the_simulated_controllers_sample_at_125_hz_up_to_ten_times_real_time() -> None:
    assert SimController("left", time_scale=10.0).sample_period_s == 1 / SAMPLE_HZ
    assert SimController("left", time_scale=1.0).sample_period_s == 1 / SAMPLE_HZ
    assert SimController("left", time_scale=400.0).sample_period_s == pytest.approx(0.32)


def test_a_simulated_run_writes_cell_log_mcap_and_keeps_the_one_before(
    plan: ldcore.Plan, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from mcap.reader import make_reader

    plan.to_mcap(tmp_path / "plan.mcap")
    folder = tmp_path / "run"
    run_cli_ok("run", str(tmp_path / "plan.mcap"), "-o", str(folder))
    argv = ["run", str(folder), "--simulate", "--time-scale", "400"]
    assert cell_main.main(argv) == 0, capsys.readouterr().err
    log = folder / cell_main.LOG_FILE
    with open(log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts = {
            c.topic: summary.statistics.channel_message_counts.get(c.id, 0)
            for c in summary.channels.values()
        }
        events = [m.data for _s, _c, m in reader.iter_messages(topics=["/cell/events"])]
    for side in ARMS:
        assert counts[f"/{side}/actual/joint_states"] > 100, counts
        assert counts[f"/{side}/actual/tcp"] == counts[f"/{side}/actual/joint_states"], counts
    assert counts["/cell/state"] == 2, counts  # each arm's state once: it never changed
    assert any(b"both programs finished" in e for e in events), events[-3:]
    first = log.read_bytes()
    assert cell_main.main(argv) == 0  # finished already: nothing moves, a new log
    assert (folder / "cell_log.1.mcap").read_bytes() == first
    assert log.exists() and log.read_bytes() != first
