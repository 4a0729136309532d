"""The QoS table is the one source of truth: every stream has an entry, publishers follow it,
docs/ARCHITECTURE.md shows it as it is, and drops are counted by sequence gaps."""

from __future__ import annotations

import re
import sys

import pytest
import zenoh

from protocol.keys import STREAM_TYPES, Keys
from protocol.qos import DROPS_COUNTED, LOSSLESS, PRIORITIES, QOS, table_rows
from runtime.agent import zenoh_qos
from runtime.drops import DropCounter
from tests.conftest import ROOT


def test_every_stream_has_a_qos_and_the_control_path_is_first():
    assert set(QOS) == set(STREAM_TYPES.values()) | {"estop"}
    for q in QOS.values():
        assert q.priority in PRIORITIES and q.congestion in ("block", "drop")
        assert q.recorder == (LOSSLESS if q.congestion == "block" else DROPS_COUNTED)
    rank = PRIORITIES.index
    assert QOS["estop"].priority == "real_time"
    assert QOS["robot_cmd"].priority == QOS["gesture"].priority == "interactive_high"
    telemetry = ("emg", "imu", "robot_state")
    assert all(QOS[s].priority == "data_low" and QOS[s].congestion == "drop" for s in telemetry)
    assert max(rank(QOS[s].priority) for s in ("estop", "robot_cmd", "gesture")) < \
        min(rank(q.priority) for s, q in QOS.items() if s in telemetry)


def test_the_zenoh_arguments_follow_the_table():
    kw = zenoh_qos(QOS["estop"])
    assert kw == {"priority": zenoh.Priority.REAL_TIME, "congestion_control": zenoh.CongestionControl.BLOCK,
                  "express": True}
    assert zenoh_qos(QOS["robot_state"])["congestion_control"] == zenoh.CongestionControl.DROP


def test_architecture_doc_shows_the_table_as_it_is():
    text = (ROOT / "docs" / "ARCHITECTURE.md").read_text()
    start = text.index("### Quality of service")
    section = text[start:text.index("\n### ", start + 1)]
    rows = [tuple(c.strip().strip("`") for c in line.strip().strip("|").split("|"))
            for line in section.splitlines() if re.match(r"\| `\w+` \|", line)]
    assert rows == table_rows()


def test_drops_are_the_gaps_in_sequence_numbers_of_drop_streams_only():
    keys = Keys()
    d = DropCounter(keys)
    state, event = keys.robot_state("r1"), keys.robot_event("r1")
    for seq in (1, 2, 5, 6, 9):   # 3, 4, 7, 8 lost
        d.note(state, seq)
    for seq in (1, 4):            # a lossless stream: not watched
        d.note(event, seq)
    d.note(state, 1)              # the publisher restarted: counting starts again
    d.note(state, 3)
    assert d.by_key() == {state: 5} and d.total() == 5


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="nice is per thread on Linux only")
def test_background_work_lowers_only_its_own_threads_priority():
    """Physics and telemetry threads give way; the callbacks' threads (here: this one) keep theirs."""
    import os
    import threading

    from runtime.agent import lower_thread_priority

    mine = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    seen = {}

    def background():
        lower_thread_priority(3)
        seen["bg"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    t = threading.Thread(target=background)
    t.start()
    t.join()
    assert seen["bg"] == min(19, mine + 3)
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == mine
    lower_thread_priority(0)  # nothing to lower
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == mine
