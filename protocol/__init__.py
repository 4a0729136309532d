"""The contract every sleevelink service speaks: keys, messages and their codec,
the schema layer for messages and YAML files, gesture vocabularies."""

__version__ = "0.1.0"
