"""``--set KEY=VALUE``: change one key of a config from the command line.

KEY is a dotted config key, with ``[i]`` for an item of a list: ``dwa.weights.heading``,
``robot.radius_m``, ``scenarios[0].start``. VALUE is read as YAML by the config loader (so
``1e-6``, ``true``, ``null`` and ``[3, 4]`` mean what they mean in a config file). The changes
are applied to the config's mapping before it is validated, so a ``--set`` is checked exactly as
the same key in the file would be, and the manifest records them.
"""

from __future__ import annotations

import re
from typing import Any, Sequence

from soadwa_cli.errors import InputError, short

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def parse_set(text: str) -> tuple[list, Any]:
    """``"a.b[2].c=VALUE"`` -> (["a", "b", 2, "c"], parsed VALUE)."""
    from soadwa_cli.yaml_loader import load_yaml_text

    if "=" not in text:
        raise InputError(f"--set: expected KEY=VALUE, got {short(text)}")
    key, value = text.split("=", 1)
    path = parse_key(key.strip(), "--set")
    try:
        parsed = load_yaml_text(value, f"--set {key.strip()}")
    except InputError as exc:
        raise InputError(f"--set {key.strip()}: the value is not valid YAML ({exc})") from None
    return path, parsed


def parse_key(key: str, option: str) -> list:
    if not key:
        raise InputError(f"{option}: empty key")
    path: list = []
    for part in key.split("."):
        m = _PART.match(part)
        if not m:
            raise InputError(f"{option}: {short(key)} is not a dotted config key (such as dwa.weights.heading)")
        path.append(m.group(1))
        path.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return path


def format_key(path: list) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def set_key(data: Any, path: list, value: Any, option: str = "--set", where: str | None = None) -> Any:
    """A copy of `data` with the value at `path` replaced (mappings and lists are copied on the way)."""
    head, rest = path[0], path[1:]
    where = where or format_key(path)
    if isinstance(head, int):
        if not isinstance(data, list) or not 0 <= head < len(data):
            raise InputError(f"{option} {where}: no list item [{head}] there")
        out = list(data)
    else:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise InputError(f"{option} {where}: the config has no mapping there")
        out = dict(data)
    if rest:
        child = out[head] if (isinstance(head, int) or head in out) else {}
        out[head] = set_key(child, rest, value, option, where)
    else:
        out[head] = value
    return out


def apply_sets(data: dict, sets: Sequence[str]) -> dict:
    """The config mapping `data` with every ``KEY=VALUE`` of `sets` applied, in order."""
    for text in sets:
        path, value = parse_set(text)
        data = set_key(data, path, value)
    return data
