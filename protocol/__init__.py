"""The contract every sleevelink service speaks: keys, messages, codec, session, runtime."""

__version__ = "0.1.0"
