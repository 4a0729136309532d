"""Gesture vocabularies: the class names a sleeve decides and command sets map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import msgspec

from ..schema import ListOf, Name, Str
from ..yamlfile import load

HERE = Path(__file__).parent


@dataclass(frozen=True)
class Vocabulary:
    name: str
    names: tuple[str, ...]
    codes: tuple[str, ...]
    rest: str

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"gesture {name!r} is not in vocabulary {self.name} "
                           f"({', '.join(self.names)})") from None

    def by_code(self, code: str) -> str:
        return self.names[self.codes.index(code)]

    def __len__(self) -> int:
        return len(self.names)


class GestureDoc(msgspec.Struct, forbid_unknown_fields=True):
    code: Name(16) | int
    name: Name(64)
    description: Str(1024) = ""


class VocabularyDoc(msgspec.Struct, forbid_unknown_fields=True):
    gestures: ListOf(GestureDoc, 1000, 1)
    name: Name() | None = None
    rest: Name(64) | None = None   # default: the first gesture


def load_vocabulary(name_or_path: str) -> Vocabulary:
    """A vocabulary shipped here by name (biosleeve16, myo8) or a YAML file of the same shape."""
    path = Path(name_or_path)
    if not path.suffix:
        path = HERE / f"{name_or_path}.yaml"
    doc, where, _raw = load(path, VocabularyDoc, "vocabulary")  # YamlFileError is a ValueError
    names = tuple(g.name for g in doc.gestures)
    codes = tuple(str(g.code) for g in doc.gestures)
    rest = doc.rest or names[0]
    for i, g in enumerate(names):
        if g in names[:i]:
            raise where.error(["gestures", i, "name"], f"{g!r} repeats")
    if rest not in names:
        raise where.error(["rest"], f"{rest!r} is not one of the gestures")
    return Vocabulary(doc.name or path.stem, names, codes, rest)
