"""stamp_edges: a bag's oldest and newest step stamps from its first and last chunks, also in
a file cut off mid-chunk (a SIGKILLed recorder), and the hole between two recordings."""
import numpy as np

from epuck_sim import ros_contract as rc
from irl_trainer.bags import BagWriter
from irl_trainer.bags import stamp_edges as se

P = 64_000_000


def _bag(path, first: int, steps: int, close: bool = True) -> BagWriter:
    topics = rc.recorded_topics(["epuck_0"])
    w = BagWriter(path, topics, qos={t: rc.topic_qos(t) for t in topics})
    for k in range(first, first + steps):
        msgs = rc.robot_step_messages("epuck_0", np.arange(8.0), [0.0, 0.0, 0.0], False, k * P)
        for topic in sorted(msgs, reverse=k % 2 == 0):       # stamped and unstamped, mixed order
            w.write(topic, msgs[topic], k * P)
        w.write("/epuck_0/cmd_vel", rc.twist_message(0.1, 0.0), k * P)
        if k % 10 == 9:
            w.flush()
    if close:
        w.close()
    return w


def test_edges_of_a_closed_and_of_a_cut_bag(tmp_path):
    _bag(tmp_path / "closed", 5, 100)
    assert se.oldest_stamp(tmp_path / "closed") == 5 * P
    assert se.newest_stamp(tmp_path / "closed") == 104 * P
    w = _bag(tmp_path / "cut", 0, 95, close=False)     # steps 90..94 never flushed
    w._stream.flush()
    f = se.mcap_file(tmp_path / "cut")
    data = f.read_bytes()
    f.write_bytes(data + b"\x06" + b"\xff" * 40)        # a torn record after the last chunk
    assert se.newest_stamp(tmp_path / "cut") == 89 * P
    assert se.oldest_stamp(tmp_path / "cut") == 0


def test_recording_gap_in_steps_and_seconds():
    gap = se.recording_gap(89 * P, 107 * P, P)
    assert gap["missing_steps"] == 17 and gap["missing_s"] == 1.088 and not gap["stamps_went_back"]
    assert se.recording_gap(89 * P, 90 * P, P)["missing_steps"] == 0
    back = se.recording_gap(89 * P, 3 * P, P)
    assert back["stamps_went_back"] and back["missing_steps"] is None


def test_edges_wait_for_a_topic_running_behind(tmp_path):
    """ls3 delivers its steps 12 and 13 two chunks (1 s of log time) after ls0's 20..39: the
    oldest stamp is ls3's, and the newest is looked for in the chunks before the last too."""
    topics = rc.recorded_topics(["epuck_0"])
    light = rc.robot_step_messages("epuck_0", np.arange(8.0), [0.0, 0.0, 0.0], False, 0)["/epuck_0/ls3"]
    with BagWriter(tmp_path / "lag", topics) as w:
        for k in range(20, 40):
            msgs = rc.robot_step_messages("epuck_0", np.arange(8.0), [0.0, 0.0, 0.0], False, k * P)
            w.write("/epuck_0/ls0", msgs["/epuck_0/ls0"], k * 50_000_000)
            if k % 10 == 9:
                w.flush()
        for j, k in enumerate((12, 13)):
            light.header.stamp = rc.ns_to_stamp(k * P)
            w.write("/epuck_0/ls3", light, (40 + j) * 50_000_000)
            w.flush()
    assert se.oldest_stamp(tmp_path / "lag") == 12 * P
    assert se.newest_stamp(tmp_path / "lag") == 39 * P
    assert se.oldest_stamp(tmp_path / "lag", window_ns=100_000_000) == 20 * P
