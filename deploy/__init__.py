"""Deployment files, installed with the package so an installed `sleevelink` finds them by name.

``zenoh/`` Zenoh configs (router, clients, TLS), ``manifests/`` launch manifests for
`sleevelink up`, ``scenarios/`` field-day scenarios for `sleevelink demo`, ``hosts/``
multi-host manifests for ``render.py``, ``acl/`` access-control roles, ``systemd/`` the
unit template, ``tls/`` the certificate script. Nothing here is imported by a service.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def folder(kind: str) -> Path:
    """One folder of deployment files (``zenoh``, ``manifests``, ``scenarios``...), installed or in a checkout."""
    return Path(str(files(__name__) / kind))


def find(kind: str, name: str | Path, suffix: str = ".yaml") -> Path:
    """A file the user named: the path itself when it exists, else ``name`` (with or without
    ``suffix``) among the files of ``folder(kind)``. A name found nowhere comes back as given,
    so the reader's own error names it."""
    path = Path(name)
    if path.exists() or path.parent != Path("."):
        return path
    for candidate in (folder(kind) / path.name, folder(kind) / f"{path.name}{suffix}"):
        if candidate.is_file():
            return candidate
    return path


def names(kind: str, suffix: str = ".yaml") -> list[str]:
    """The names ``find`` knows in one folder (for help texts and errors)."""
    return sorted(p.name.removesuffix(suffix) for p in folder(kind).glob(f"*{suffix}"))
