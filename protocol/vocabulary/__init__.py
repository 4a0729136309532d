"""Gesture vocabularies: the class names a sleeve decides and command sets map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..yamlfile import read_yaml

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


def load_vocabulary(name_or_path: str) -> Vocabulary:
    """A vocabulary shipped here by name (biosleeve16, myo8) or a YAML file of the same shape."""
    path = Path(name_or_path)
    if not path.suffix:
        path = HERE / f"{name_or_path}.yaml"
    doc = read_yaml(path, "vocabulary")  # YamlFileError is a ValueError naming the file
    try:
        gestures = doc["gestures"]
        names = tuple(str(g["name"]) for g in gestures)
        codes = tuple(str(g["code"]) for g in gestures)
        rest = str(doc.get("rest", names[0]))
    except (KeyError, TypeError, IndexError) as e:
        raise ValueError(f"vocabulary {path}: expected 'gestures' as a list of {{code, name}} ({e})") from None
    if len(set(names)) != len(names):
        raise ValueError(f"vocabulary {path}: gesture names repeat")
    if rest not in names:
        raise ValueError(f"vocabulary {path}: rest gesture {rest!r} is not in the list")
    return Vocabulary(str(doc.get("name", path.stem)), names, codes, rest)
