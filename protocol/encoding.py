"""What a sample's Zenoh encoding says: ``application/msgpack;<message type>``.

Every protocol message is put with this encoding, so a subscriber (the
recorder, a stranger's client, ``z_sub``) learns the type from the sample
itself, not from the key it came on. The schema part is the message's
``TYPE`` as in ``protocol.messages``.
"""

from __future__ import annotations

MEDIA_TYPE = "application/msgpack"


def encoding_for(type_name: str) -> str:
    """``application/msgpack;robot_state`` for a message of type ``robot_state``."""
    return f"{MEDIA_TYPE};{type_name}"


def type_of(encoding: object) -> str | None:
    """The message type an encoding names (anything whose ``str`` is the encoding), or None."""
    media, sep, schema = str(encoding).partition(";")
    return schema if sep and media == MEDIA_TYPE and schema else None
