"""The case files of a batch: finding them, their hashes, and the structure key that groups them.

A batch reads a folder (its ``*.toml`` files, not recursive) or a list file (one path per line,
relative to the list file's folder; blank lines and ``#`` comments are ignored). Each file is read
once, by the process that runs the batch: its bytes give the SHA-256 that a resumed batch compares,
and its text travels to the worker, so that the workers of a cluster need no shared file system.

A TOML file that holds neither ``schema`` nor ``[[vehicles]]`` is not a case file (a tool's
configuration, notes): it is listed as skipped. A file that is not valid TOML may be a broken case
file: it becomes an error row.

:func:`structure_key` is read from the TOML text alone (no validation, no JAX), so that the process
that runs the batch stays light however many cases it hands out.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from pathlib import Path
from typing import Any


class BatchInputError(ValueError):
    """A batch that cannot start: the message names the argument or file and the rule."""


@dataclasses.dataclass(frozen=True)
class CaseFile:
    """One case file of a batch.

    Attributes
    ----------
    key : the file's name in the results: its path relative to the folder, or as the list file
        writes it.
    path : where it was read.
    sha256 : hex digest of its bytes.
    text : its text (UTF-8), or None where it could not be read.
    error : why it cannot be a case (unreadable, not UTF-8, not TOML), or None.
    structure : :func:`structure_key` of its TOML ("" where it has none).
    """

    key: str
    path: Path
    sha256: str
    text: str | None
    error: str | None
    structure: str


def structure_key(data: dict[str, Any]) -> str:
    """A short hash of what fixes a case's compiled code, read from its TOML table.

    Two cases with the same key build problems with the same static
    :class:`invrecon.inverse.problem.Structure` and the same shapes of their ``Known`` and
    ``Evidence`` pytrees, so that the JAX functions compiled for one serve the other: the unknowns as
    (kind, position of the vehicle in ``[impact]``) pairs, the impulse-ratio form of ``[impact]``,
    the ``[simulation]`` table as written (the integration settings) and the number of corners of each
    friction zone. Cases whose keys differ may still share code (a step written ``"10 ms"`` in one and
    ``0.01`` in the other); they are then only compiled once more.
    """
    solve = _table(data.get("solve"))
    impact = _table(data.get("impact"))
    ids = [_table(v).get("id") for v in _list(impact.get("vehicles"))]
    slots = []
    for name in _list(solve.get("unknowns")):
        kind, _, vehicle = str(name).partition(".")
        slots.append([kind, ids.index(vehicle) if vehicle in ids else vehicle])
    ratio = "fraction" if "impulse_ratio_fraction" in impact else "ratio"
    simulation = sorted([str(k), repr(v)] for k, v in _table(data.get("simulation")).items())
    zones = [
        len(_list(_table(z).get("polygon"))) for z in _list(_table(data.get("scene")).get("friction_zones"))
    ]
    text = json.dumps([slots, ratio, simulation, zones])
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def is_case_file(data: dict[str, Any]) -> bool:
    """Whether a TOML table is meant as a case file: it has ``schema`` or ``[[vehicles]]``."""
    return "schema" in data or "vehicles" in data


def read_case_file(path: Path, key: str) -> tuple[CaseFile | None, str | None]:
    """The case file at ``path``, or None and why it is skipped (a TOML file that is not a case)."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        return CaseFile(key, path, "", None, f"{key}: cannot be read ({err.strerror or err})", ""), None
    digest = hashlib.sha256(raw).hexdigest()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        return CaseFile(key, path, digest, None, f"{key}: not UTF-8 text ({err})", ""), None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        return CaseFile(key, path, digest, text, f"{key}: not valid TOML: {err}", ""), None
    if not is_case_file(data):
        return None, "no schema key and no [[vehicles]]: not a case file"
    return CaseFile(key, path, digest, text, None, structure_key(data)), None


def find_case_files(source: Path) -> tuple[list[CaseFile], list[tuple[str, str]]]:
    """The case files of a folder or list file, and the files skipped with the reason.

    Raises
    ------
    BatchInputError
        When ``source`` does not exist, is a single ``.toml`` file, or names no file at all.
    """
    if source.is_dir():
        entries = [(p.name, p) for p in sorted(source.glob("*.toml")) if p.is_file()]
        if not entries:
            raise BatchInputError(f"{source}: the folder holds no .toml file")
    elif source.is_file():
        if source.suffix.lower() == ".toml":
            raise BatchInputError(
                f"{source}: a single case file; give a folder of case files or a list file (one path a "
                "line), or run invrecon solve on it"
            )
        entries = _listed(source)
    else:
        raise BatchInputError(f"{source}: no such folder or list file")
    cases, skipped = [], []
    for key, path in entries:
        case, reason = read_case_file(path, key)
        if case is None:
            skipped.append((key, reason))
        else:
            cases.append(case)
    return cases, skipped


def _listed(source: Path) -> list[tuple[str, Path]]:
    """The (key, path) pairs of a list file, each path once, in order."""
    try:
        lines = source.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise BatchInputError(f"{source}: the list file cannot be read ({err})") from None
    entries: dict[str, Path] = {}
    for line in lines:
        name = line.split("#", 1)[0].strip()
        if name and name not in entries:
            entries[name] = source.parent / name
    if not entries:
        raise BatchInputError(f"{source}: the list file names no case file")
    return list(entries.items())


def _table(value: Any) -> dict[str, Any]:
    return value if isinstance(value, dict) else {}


def _list(value: Any) -> list[Any]:
    return value if isinstance(value, list) else []
