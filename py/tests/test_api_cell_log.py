"""`ldcore.CellLog`, the flight recorder (cell_log.mcap), written with the calls the executor
makes and read back with the `mcap` package (and `mcap-protobuf-support` for Foxglove's
messages): the topics and schemas of run.mcap's planned ones, what each message holds, the
URDFs, and a recorder that refuses bad input and writes nothing more once closed."""

from __future__ import annotations

import json
import math
from pathlib import Path

import ldcore
import pytest

Q = [0.1, -1.2, 1.3, -1.4, -1.5, 0.6]


def write_log(path: Path, cell: ldcore.Cell | None = None) -> None:
    log = ldcore.CellLog(path, cell)
    for k in range(10):
        t = k * 0.01
        for side in ("left", "right"):
            log.joint_state(side, t, [q + 0.001 * k for q in Q], [0.1] * 6)
            log.tcp(side, t, [0.4, 0.1, 0.2, 0.0, 3.1, 0.0])
    log.joint_state("left", 0.2, Q)  # no speeds
    log.state("left", 0.0, "RUNNING", "NORMAL", "PLAYING")
    log.state("left", 0.05, "RUNNING", "PROTECTIVE_STOP", "PAUSED")
    log.event(0.05, "FAULT: left arm protective stop")
    log.event(0.01, "left step 3: movej travel (4 waypoints)")
    log.close()
    log.close()  # closing twice does nothing


def test_the_recorder_writes_run_mcaps_encodings(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path = tmp_path / "cell_log.mcap"
    write_log(path)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summ = reader.get_summary()
        assert summ is not None and summ.chunk_indexes
        topics = {c.topic: c for c in summ.channels.values()}
        schema = {t: summ.schemas[c.schema_id].name for t, c in topics.items()}
        assert schema["/left/actual/joint_states"] == "foxglove.JointStates"
        assert schema["/left/actual/joint_states/ros2"] == "sensor_msgs/msg/JointState"
        assert schema["/right/actual/tcp"] == "foxglove.PoseInFrame"
        assert schema["/cell/events"] == "foxglove.Log"
        assert schema["/left/robot_description"] == "std_msgs/msg/String"
        assert topics["/cell/state"].message_encoding == "json"
        counts = {t: summ.statistics.channel_message_counts.get(c.id, 0) for t, c in topics.items()}
        assert counts["/left/actual/joint_states"] == 11
        assert counts["/right/actual/joint_states/ros2"] == 10
        assert counts["/left/actual/tcp"] == counts["/right/actual/tcp"] == 10
        assert counts["/cell/state"] == 2 and counts["/cell/events"] == 2
        names = sorted(a.name for a in reader.iter_attachments())
        assert names == ["left_ur5e.urdf", "right_ur5e.urdf"]

        seen: dict[str, int] = {}
        for _s, channel, message, msg in reader.iter_decoded_messages(
            topics=["/left/actual/joint_states", "/cell/events", "/left/actual/tcp"]
        ):
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            if channel.topic == "/left/actual/joint_states":
                # the joint names of run.mcap's planned topic
                names = ["left_" + x for x in ldcore.ur5e.joint_names]
                assert [j.name for j in msg.joints] == names
                k = round(message.log_time / 1e7)
                if message.log_time == 200_000_000:
                    assert [j.position for j in msg.joints] == Q
                    assert not any(j.HasField("velocity") for j in msg.joints)
                else:
                    assert [j.position for j in msg.joints] == pytest.approx(
                        [q + 0.001 * k for q in Q]
                    )
                    assert [j.velocity for j in msg.joints] == [0.1] * 6
            elif channel.topic == "/cell/events":
                levels = {4: "error", 2: "info"}
                assert levels[msg.level] == ("error" if msg.message.startswith("FAULT") else "info")
            else:
                assert msg.frame_id == "world"
                o = msg.pose.orientation
                assert math.isclose(o.x**2 + o.y**2 + o.z**2 + o.w**2, 1.0, rel_tol=1e-9)
        assert seen == {"/left/actual/joint_states": 11, "/cell/events": 2, "/left/actual/tcp": 10}
        states = [json.loads(m.data) for _s, _c, m in reader.iter_messages(topics=["/cell/state"])]
        assert [s["safety_status"] for s in states] == ["NORMAL", "PROTECTIVE_STOP"]
        assert states[1] == {
            "arm": "left",
            "t_s": 0.05,
            "robot_mode": "RUNNING",
            "safety_status": "PROTECTIVE_STOP",
            "program_state": "PAUSED",
        }


def test_the_tcp_is_placed_by_the_cell(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    def left_tcp(cell: ldcore.Cell | None) -> tuple[float, float, float]:
        path = tmp_path / f"{id(cell)}.mcap"
        write_log(path, cell)
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _s, _c, _m, msg in reader.iter_decoded_messages(topics=["/left/actual/tcp"]):
                p = msg.pose.position
                return (p.x, p.y, p.z)
        raise AssertionError("no tcp message")

    toml = ldcore.Cell.default().to_toml()
    moved = toml.replace("base_origin_m = [-0.52, 0.0, 0.0]", "base_origin_m = [-0.51, 0.0, 0.0]")
    assert moved != toml, "the left arm's base is where the default cell has it"
    a = left_tcp(None)
    assert a == left_tcp(ldcore.Cell.default())
    # the pose is in the world, not in the arm's base frame, and moves with the base
    assert max(abs(a[0] - 0.4), abs(a[1] - 0.1), abs(a[2] - 0.2)) > 0.05
    b = left_tcp(ldcore.Cell.from_toml(moved))
    assert math.dist(a, b) == pytest.approx(0.01, abs=1e-9)


def test_bad_input_and_a_closed_recorder_are_refused(tmp_path: Path) -> None:
    log = ldcore.CellLog(tmp_path / "cell_log.mcap")
    assert log.path == tmp_path / "cell_log.mcap"
    with pytest.raises(ValueError, match="6 numbers"):
        log.joint_state("left", 0.0, [0.0] * 5)
    with pytest.raises(ValueError, match="non-finite"):
        log.tcp("left", 0.0, [0.0, 0.0, math.nan, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="side"):
        log.joint_state("middle", 0.0, Q)
    log.event(0.0, "bad input writes nothing and leaves the recorder open")
    with ldcore.CellLog(tmp_path / "other.mcap") as other:
        other.event(0.0, "start")
    with pytest.raises(RuntimeError, match="closed"):
        other.event(0.1, "after the end")
    log.close()
    with pytest.raises(RuntimeError, match="closed"):
        log.joint_state("left", 0.0, Q)
    with pytest.raises(ldcore.LdIOError):
        ldcore.CellLog(tmp_path / "no" / "such" / "dir" / "cell_log.mcap")
