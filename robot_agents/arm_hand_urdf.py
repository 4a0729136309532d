"""A Panda carrying the five-fingered hand instead of its gripper (seed 002 §3.1: a dexterous hand on the arm).

``hand_on_arm(panda_urdf)`` writes one URDF: the Panda's links 0-8 (its hand,
fingers and grasp target dropped), robot_agents/urdf/hand.urdf mounted on the
flange (panda_link8) with its fingers pointing out along the flange's z, and a
``tool`` link: the tool frame {T} of seed 002, z along the fingers, at the middle
of the grasp region, turned about z as the Panda's own grasp target is, so a
"pointing down" orientation means the same for both end effectors. One
multibody, so IK and physics see a single rigid chain.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pybullet_data

HAND_URDF = Path(__file__).parent / "urdf" / "hand.urdf"
PANDA_GRIPPER_LINKS = ("panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget")
HAND_PREFIX = "hand_"
TOOL_LINK = "tool"
# the palm's heel against the flange, fingers along the flange's z (palm x -> flange z)
PALM_MOUNT = {"xyz": "0 0 0.05", "rpy": "0 -1.5707963268 0"}
# {T}: 0.1 m out from the flange (between the fingers), turned like panda_grasptarget
TOOL_MOUNT = {"xyz": "0 0 0.1", "rpy": "0 0 -0.785398163397"}
# On the arm the four fingers curl on past the perpendicular, back toward the palm's heel, so a
# bottle held against the palm is squeezed between them and the heel (a power grasp).
FINGER_WRAP_RAD = 2.4
WRAPPING = ("f1_index_joint", "f2_middle_joint", "f4_ring_joint", "f5_little_joint")


def hand_on_arm(panda_urdf: str) -> str:
    """Path of the combined URDF (written once per content into the temp directory)."""
    src = Path(panda_urdf) if os.path.isabs(panda_urdf) else Path(pybullet_data.getDataPath()) / panda_urdf
    panda = ET.parse(src).getroot()
    for link in list(panda.findall("link")):
        if link.get("name") in PANDA_GRIPPER_LINKS:
            panda.remove(link)
    for joint in list(panda.findall("joint")):
        if joint.find("child").get("link") in PANDA_GRIPPER_LINKS:
            panda.remove(joint)
    for mesh in panda.iter("mesh"):  # absolute mesh paths: the file is written elsewhere
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            name = name[len("package://"):]
        mesh.set("filename", str((src.parent / name).resolve()))
    hand = ET.parse(HAND_URDF).getroot()
    for link in hand.findall("link"):
        link.set("name", HAND_PREFIX + link.get("name"))
        panda.append(link)
    for joint in hand.findall("joint"):
        if joint.get("name") in WRAPPING:
            joint.find("limit").set("upper", str(FINGER_WRAP_RAD))
        joint.set("name", HAND_PREFIX + joint.get("name"))
        for end in ("parent", "child"):
            joint.find(end).set("link", HAND_PREFIX + joint.find(end).get("link"))
        panda.append(joint)
    panda.append(_fixed("hand_mount", "panda_link8", HAND_PREFIX + "palm", PALM_MOUNT))
    tool = ET.SubElement(panda, "link", name=TOOL_LINK)
    inertial = ET.SubElement(tool, "inertial")
    ET.SubElement(inertial, "mass", value="0.001")
    ET.SubElement(inertial, "inertia", ixx="1e-7", iyy="1e-7", izz="1e-7", ixy="0", ixz="0", iyz="0")
    panda.append(_fixed("tool_frame", "panda_link8", TOOL_LINK, TOOL_MOUNT))
    text = ET.tostring(panda, encoding="unicode")
    out = Path(tempfile.gettempdir()) / f"sleevelink-panda-hand-{hashlib.sha1(text.encode()).hexdigest()[:12]}.urdf"
    if not out.exists():
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        tmp.replace(out)  # atomic: agents starting together never read half a file
    return str(out)


def _fixed(name: str, parent: str, child: str, origin: dict) -> ET.Element:
    j = ET.Element("joint", name=name, type="fixed")
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=child)
    ET.SubElement(j, "origin", **origin)
    return j
