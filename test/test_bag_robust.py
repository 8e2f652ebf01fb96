"""Bags outside the demo (issue 10): QoS the nodes offer, mcap fallback, hostile files, rosbag2
directories, namespaced recordings."""
import io
from pathlib import Path

import pytest

from softfinger_ros.bag import cdr, schemas
from softfinger_ros.bag.process import process_bag
from softfinger_ros.bag.qos import parse_profiles
from softfinger_ros.bag.reader import BagReader
from softfinger_ros.bag.writer import BagWriter
from softfinger_ros.cli import main

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "bags" / "swing_sequence.mcap"
JOINTS = ("right_finger_joint", "left_finger_joint")


def _run(capsys, *args):
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err.strip()


def _channels(path):
    with BagReader(path) as reader:
        for _ in reader.messages(check_order=False):
            pass
        return {c.topic: c for c in reader.channels.values()}


# ---- item 17: process records what the live nodes offer --------------------------------------

def test_process_records_solver_status_with_the_qos_the_live_node_offers(tmp_path, ros):
    from softfinger_ros.bag.live import offered_profile
    from softfinger_ros.nodes.solver_node import SolverNode

    ros.add(SolverNode(context=ros.context))
    probe = ros.node("qos_probe")
    assert ros.spin_until(lambda: probe.get_publishers_info_by_topic("/solver_status"))
    offers = {topic: [offered_profile(i.qos_profile) for i in probe.get_publishers_info_by_topic(topic)]
              for topic in ("/solver_status", "/object_pose", "/fingertip_displacements",
                            "/potential_energy")}
    out = tmp_path / "out.mcap"
    process_bag(BUNDLED, out)
    channels = _channels(out)
    for topic, offered in offers.items():
        recorded = parse_profiles(channels[topic].metadata["offered_qos_profiles"])
        assert [(p.reliability, p.durability, p.history, p.depth) for p in recorded] == \
            [(p.reliability, p.durability, p.history, p.depth) for p in offered], topic
    [status] = parse_profiles(channels["/solver_status"].metadata["offered_qos_profiles"])
    assert (status.reliability, status.durability) == ("reliable", "transient_local")


# ---- item 18: the lean mcap path is only taken on the checked mcap version ------------------

def _bag_bytes(tmp_path, name, compression):
    path = tmp_path / name / "same_name.mcap"      # the file name is in the rosbag2 metadata
    path.parent.mkdir()
    with BagWriter(path, compression=compression, chunk_size=4000) as bag:
        bag.add_topic("/joint_states", schemas.JOINT_STATE)
        bag.add_topic("/energy", schemas.FLOAT64)
        for i in range(600):
            header = cdr.Header(cdr.Time(1, i), "")
            bag.write("/joint_states", cdr.encode_joint_state(
                cdr.JointState(header, JOINTS, (0.01 * i, 0.02), (), ())), 10**9 + i * 10**6)
            if i % 3 == 0:
                bag.write("/energy", cdr.encode_float64(i / 7), 10**9 + i * 10**6 + 1)
    return path.read_bytes()


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_stock_mcap_writer_fallback_writes_the_same_bytes(tmp_path, monkeypatch, compression):
    import mcap
    from mcap.writer import Writer

    from softfinger_ros.bag import writer

    assert writer._McapWriter.lean == (mcap.__version__ in writer.LEAN_MCAP_VERSIONS)
    stock_calls = []
    stock = Writer.add_message

    def counting(self, *args, **kwargs):
        stock_calls.append(1)
        return stock(self, *args, **kwargs)

    monkeypatch.setattr(Writer, "add_message", counting)
    lean = _bag_bytes(tmp_path, "lean", compression)
    assert stock_calls == [] or not writer._McapWriter.lean    # the pinned mcap: lean path
    monkeypatch.setattr(writer._McapWriter, "lean", False)     # e.g. an apt mcap of another version
    fallback = _bag_bytes(tmp_path, "fallback", compression)
    assert len(stock_calls) == 800
    assert fallback == lean


def test_writer_falls_back_when_mcaps_private_state_is_missing(tmp_path, monkeypatch):
    from softfinger_ros.bag import writer

    monkeypatch.setattr(writer, "_PRIVATE_STATE", writer._PRIVATE_STATE + ("_Writer__gone",))
    buf = io.BytesIO()
    w = writer._McapWriter(buf)
    w.start(profile="ros2", library="test")
    assert w.lean is False
