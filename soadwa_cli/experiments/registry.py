"""The named algorithms that configs refer to (SPEC 5), in one registry read from data.

The built-in entries live in ``algorithms.yaml`` next to this module. A global-only algorithm is a
stopping point of the improved-A* pipeline; its path is the result. A closed-loop algorithm is a
global path (or none), a guidance rule and a set of DWA evaluation terms, driven through the
simulator; the ablations differ only in these fields. An algorithm may also name a method profile
and override keys of the config's ``global_planner`` and ``dwa`` sections for itself alone
(:func:`soadwa_cli.experiments.config.algorithm_settings` resolves them).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from types import MappingProxyType
from typing import Any, Literal, Mapping

import yaml

from soadwa_cli.errors import InputError
from soadwa_cli.experiments import schema
from soadwa_cli.experiments.profiles import PROFILE_NAMES

CLASSIC_TERMS = ("heading", "velocity", "clearance")
PATH_TERMS = ("path_distance", "path_heading")
TERM_NAMES = CLASSIC_TERMS + PATH_TERMS + ("dynamic",)
GLOBAL_METHODS = ("astar", "astar_pruned", "improved_astar")
GUIDANCE_RULES = ("goal", "key_points", "astar_turns", "spline_samples")


@dataclass(frozen=True)
class AlgorithmSpec:
    """One named algorithm (see ``algorithms.yaml`` for the meaning of each field)."""

    name: str
    description: str = ""
    global_method: Literal["astar", "astar_pruned", "improved_astar"] | None = None
    guidance: Literal["goal", "key_points", "astar_turns", "spline_samples"] | None = None
    terms: tuple[str, ...] = ()
    profile: Literal["article", "soadwa"] | None = None
    global_planner: Mapping[str, Any] = field(default_factory=dict, compare=False)
    dwa: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        bad = [t for t in self.terms if t not in TERM_NAMES]
        if bad:
            raise ValueError(f"unknown evaluation term {bad[0]!r} (known: {', '.join(TERM_NAMES)})")
        if self.guidance is None and self.terms:
            raise ValueError("a global-only algorithm (no guidance) has no evaluation terms")
        if self.guidance is not None and not self.terms:
            raise ValueError("a closed-loop algorithm needs at least one evaluation term")
        if self.guidance not in (None, "goal") and self.global_method is None:
            raise ValueError(f"guidance {self.guidance!r} needs a global_method")
        if self.guidance is None and self.global_method is None:
            raise ValueError("an algorithm needs a global_method, a guidance, or both")
        for name in ("global_planner", "dwa"):
            value = getattr(self, name)
            if not isinstance(value, Mapping):
                raise ValueError(f"'{name}' must be a mapping of config keys")
            object.__setattr__(self, name, MappingProxyType(dict(value)))
        assert self.profile is None or self.profile in PROFILE_NAMES

    @property
    def closed_loop(self) -> bool:
        return self.guidance is not None

    def as_dict(self) -> dict:
        return {f.name: (dict(v) if isinstance(v := getattr(self, f.name), Mapping) else
                         list(v) if isinstance(v, tuple) else v) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class _Entry:
    """The fields of an entry in a registry file (its name is the mapping key)."""

    description: str = ""
    global_method: Literal["astar", "astar_pruned", "improved_astar"] | None = None
    guidance: Literal["goal", "key_points", "astar_turns", "spline_samples"] | None = None
    terms: list[str] = field(default_factory=list)
    profile: Literal["article", "soadwa"] | None = None
    global_planner: Any = None
    dwa: Any = None


def spec_from_mapping(name: str, data: Any, key: str, source: str) -> AlgorithmSpec:
    """Validate one registry entry (a mapping) into an AlgorithmSpec."""
    entry = schema.build(_Entry, data, key, source)
    try:
        return AlgorithmSpec(name, entry.description, entry.global_method, entry.guidance, tuple(entry.terms),
                             entry.profile, entry.global_planner or {}, entry.dwa or {})
    except ValueError as exc:
        raise InputError(f"key '{key}': {exc}", source=source) from None


@lru_cache(maxsize=1)
def builtin_algorithms() -> Mapping[str, AlgorithmSpec]:
    """The built-in registry, read once from ``algorithms.yaml``."""
    text = resources.files("soadwa_cli.experiments").joinpath("algorithms.yaml").read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    return MappingProxyType({name: spec_from_mapping(name, entry, name, "algorithms.yaml")
                             for name, entry in data.items()})


class _Registry(Mapping):
    """Read-only view of the built-in registry (loaded lazily)."""

    def __getitem__(self, name: str) -> AlgorithmSpec:
        return builtin_algorithms()[name]

    def __iter__(self):
        return iter(builtin_algorithms())

    def __len__(self) -> int:
        return len(builtin_algorithms())


ALGORITHMS: Mapping[str, AlgorithmSpec] = _Registry()


def get_algorithm(name: str) -> AlgorithmSpec:
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise InputError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


def check_algorithm_names(names: list[str], key: str, source: str) -> None:
    if not names:
        raise InputError(f"key '{key}': needs at least one algorithm", source=source)
    for i, name in enumerate(names):
        if name not in ALGORITHMS:
            raise InputError(f"key '{key}[{i}]': unknown algorithm {name!r} (known: {', '.join(ALGORITHMS)})",
                             source=source)
    if len(set(names)) != len(names):
        raise InputError(f"key '{key}': an algorithm is listed twice", source=source)
