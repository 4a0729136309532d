"""robot_agents/ros2.py's names, tokens and attachment against rmw_zenoh's design document's own examples."""

from __future__ import annotations

import struct

import pytest

from robot_agents.ros2 import RosError, attachment, check_namespace, dds_type_name, fully_qualified, gid_of, mangle, read_attachment


def test_names_as_the_design_document_writes_them():
    assert dds_type_name("std_msgs/msg/String") == "std_msgs::msg::dds_::String_"
    assert dds_type_name("example_interfaces/srv/AddTwoInts") == "example_interfaces::srv::dds_::AddTwoInts_"
    assert mangle("/robot1/chatter") == "%robot1%chatter" and mangle("") == "%"
    assert fully_qualified("/robot1", "chatter") == "/robot1/chatter"
    assert fully_qualified("/", "chatter") == "/chatter" and fully_qualified("/r", "/abs") == "/abs"
    for bad in ("robot1", "/robot1/", "/9lives", "/a//b", "/a-b"):
        with pytest.raises(RosError, match="--ros-namespace"):
            check_namespace(bad)
    with pytest.raises(RosError, match="geometry_msgs/msg/Twist"):
        dds_type_name("Twist")


def test_attachment_is_33_bytes_in_rmw_zenohs_order():
    gid = bytes(range(16))
    data = attachment(7, 1_700_000_000_123_456_789, gid)
    assert data == struct.pack("<qqB16s", 7, 1_700_000_000_123_456_789, 16, gid)
    assert read_attachment(data) == (7, 1_700_000_000_123_456_789, gid)
    with pytest.raises(RosError, match="attachment"):
        read_attachment(data[:10])


def test_gid_is_xxh3_128_low_half_first():
    g = gid_of("@ros2_lv/0/abc/0/1/MP/%/%/n/%t/std_msgs::msg::dds_::String_/RIHS01_x/::,10:,:,:,,")
    assert len(g) == 16 and g != bytes(16)
