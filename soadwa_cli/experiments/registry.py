"""The named algorithms that configs refer to (SPEC 5), in one registry read from data.

The built-in entries live in ``algorithms.yaml`` next to this module. A global-only algorithm is a
stopping point of the improved-A* pipeline; its path is the result. A closed-loop algorithm is a
global path (or none), a guidance rule and a set of DWA evaluation terms, driven through the
simulator; the ablations differ only in these fields. An algorithm may also name a method profile
and override keys of the config's ``global_planner`` and ``dwa`` sections for itself alone
(:func:`soadwa_cli.experiments.config.algorithm_settings` resolves them).

A config's ``algorithms:`` list may define algorithms of its own beside the registry's names
(:func:`parse_algorithm_list`): a mapping with a ``name`` and, optionally, a ``base`` (a
built-in, or an algorithm defined earlier in the same list) whose fields it starts from. An
algorithm has two slots: its global planner (``global_method``, or a
``global_planner_plugin``) and its local planner (the DWA with its ``terms``, or a
``local_planner_plugin``); filling a slot in a variant replaces what the base had there. The
plugins are described in :mod:`soadwa_cli.experiments.plugins`.

The shorthand ``{global: G, local: L}`` pairs the global planner of a global-only algorithm G
(``navfn``, ``theta_star``, ``improved_astar``, ...) with the local planner of a closed-loop
algorithm L (``mppi``, ``dwb``, ``soa_dwa``, ...): L's algorithm with G's global slot, guided by
G's key points (``guidance: key_points``), named ``G+L`` unless it has a ``name``; it may add
``global_planner_options`` and ``local_planner_options`` (on top of G's and L's own).
"""

from __future__ import annotations

import dataclasses
import re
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
    global_planner_plugin: str | None = None  # "module:attribute", "file.py:attribute" or an entry-point name
    global_planner_options: Mapping[str, Any] = field(default_factory=dict, compare=False)
    local_planner_plugin: str | None = None
    local_planner_options: Mapping[str, Any] = field(default_factory=dict, compare=False)
    base: str | None = field(default=None, compare=False)  # the algorithm a config's variant started from
    navigation: Mapping[str, Any] = field(default_factory=dict, compare=False)  # overrides of `navigation`

    def __post_init__(self) -> None:
        bad = [t for t in self.terms if t not in TERM_NAMES]
        if bad:
            raise ValueError(f"unknown evaluation term {bad[0]!r} (known: {', '.join(TERM_NAMES)})")
        if len(set(self.terms)) != len(self.terms):
            raise ValueError("an evaluation term is listed twice")
        has_global = self.global_method is not None or self.global_planner_plugin is not None
        if self.global_method is not None and self.global_planner_plugin is not None:
            raise ValueError("give either a global_method or a global_planner_plugin, not both")
        if self.guidance is None and self.terms:
            raise ValueError("a global-only algorithm (no guidance) has no evaluation terms")
        if self.guidance is None and self.local_planner_plugin is not None:
            raise ValueError("a local_planner_plugin needs a guidance (goal, key_points, astar_turns or "
                             "spline_samples)")
        if self.local_planner_plugin is not None and self.terms:
            raise ValueError("evaluation terms belong to the built-in DWA; a local_planner_plugin takes none")
        if self.guidance is not None and not self.terms and self.local_planner_plugin is None:
            raise ValueError("a closed-loop algorithm needs at least one evaluation term (or a local_planner_plugin)")
        if self.guidance not in (None, "goal") and not has_global:
            raise ValueError(f"guidance {self.guidance!r} needs a global_method or a global_planner_plugin")
        if self.global_planner_plugin is not None and self.guidance not in (None, "key_points"):
            raise ValueError("with a global_planner_plugin the guidance is key_points (the plugin's key points, "
                             "else its path) or none (a global-only algorithm)")
        if self.guidance is None and not has_global:
            raise ValueError("an algorithm needs a global_method, a guidance, or both")
        for name in ("global_planner", "dwa", "navigation", "global_planner_options", "local_planner_options"):
            value = getattr(self, name)
            if not isinstance(value, Mapping):
                raise ValueError(f"'{name}' must be a mapping")
            object.__setattr__(self, name, MappingProxyType(dict(value)))
        for name in ("global_planner_options", "local_planner_options"):
            bad_keys = [k for k in getattr(self, name) if not (isinstance(k, str) and k.isidentifier())]
            if bad_keys:
                raise ValueError(f"'{name}': {bad_keys[0]!r} is not a keyword argument name")
        if self.global_planner_options and self.global_planner_plugin is None:
            raise ValueError("'global_planner_options' needs a global_planner_plugin")
        if self.local_planner_options and self.local_planner_plugin is None:
            raise ValueError("'local_planner_options' needs a local_planner_plugin")
        assert self.profile is None or self.profile in PROFILE_NAMES

    @property
    def closed_loop(self) -> bool:
        return self.guidance is not None

    @property
    def global_key(self):
        """What the runner plans this algorithm's global path with: the name of a built-in method,
        or a :class:`~soadwa_cli.experiments.plugins.PluginRef` of its global planner plugin."""
        if self.global_planner_plugin is None:
            return self.global_method
        from soadwa_cli.experiments.plugins import PluginRef

        return PluginRef.make(self.global_planner_plugin, self.global_planner_options, "global", self.name)

    @property
    def uses_plugins(self) -> bool:
        return self.global_planner_plugin is not None or self.local_planner_plugin is not None

    def __reduce__(self):  # the read-only mappings do not pickle: rebuild from plain data
        return (_rebuild_spec, (self.as_dict(),))

    def as_dict(self) -> dict:
        return {f.name: (_plain(v) if isinstance(v := getattr(self, f.name), Mapping) else
                         list(v) if isinstance(v, tuple) else v) for f in dataclasses.fields(self)}


def _rebuild_spec(data: dict) -> "AlgorithmSpec":
    return AlgorithmSpec(**{**data, "terms": tuple(data.get("terms", ()))})


def _plain(value: Any) -> Any:
    """Mappings (read-only views too) and sequences as plain dicts and lists, all the way down."""
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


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
    navigation: Any = None
    global_planner_plugin: str | None = None
    global_planner_options: Any = None
    local_planner_plugin: str | None = None
    local_planner_options: Any = None


def spec_from_mapping(name: str, data: Any, key: str, source: str, base: str | None = None) -> AlgorithmSpec:
    """Validate one registry entry (a mapping) into an AlgorithmSpec."""
    entry = schema.build(_Entry, data, key, source)
    for label in ("global_planner", "dwa", "navigation", "global_planner_options", "local_planner_options"):
        value = getattr(entry, label)
        if value is not None and not isinstance(value, dict):
            raise InputError(f"key '{key}.{label}': expected a mapping", source=source)
    for label in ("global_planner_plugin", "local_planner_plugin"):
        value = getattr(entry, label)
        if value is not None and not value.strip():
            raise InputError(f"key '{key}.{label}': must not be empty", source=source)
    try:
        return AlgorithmSpec(name, entry.description, entry.global_method, entry.guidance, tuple(entry.terms),
                             entry.profile, entry.global_planner or {}, entry.dwa or {},
                             entry.global_planner_plugin, entry.global_planner_options or {},
                             entry.local_planner_plugin, entry.local_planner_options or {}, base,
                             entry.navigation or {})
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


def get_algorithm(name: str, cfg=None) -> AlgorithmSpec:
    """The algorithm called `name`: one of config `cfg`'s (its own definitions, then the built-ins),
    or without `cfg` a built-in."""
    if cfg is not None:
        return cfg.algorithm(name)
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


# ----------------------------------------------------------------------------- a config's own algorithms

NAME_PATTERN = re.compile(r"^[A-Za-z][A-Za-z0-9_.+-]{0,63}$")
#: the keys of an algorithm defined in a config (besides those of a registry entry)
INLINE_ONLY_KEYS = ("name", "base", "weights")
_SLOT_GLOBAL = ("global_method", "global_planner_plugin")
_SLOT_LOCAL = ("terms", "local_planner_plugin")


def parse_algorithm_list(items: Any, key: str, source: str) -> tuple[list[str], tuple[AlgorithmSpec, ...]]:
    """A config's ``algorithms`` list -> (the names, in order; the specs of every one of them).

    Each item is a registry name or a mapping that defines an algorithm (see the module
    docstring). Errors name the file and ``algorithms[i].field``.
    """
    if not isinstance(items, list):
        raise InputError(f"key '{key}': expected a list of algorithm names or definitions", source=source)
    if not items:
        raise InputError(f"key '{key}': needs at least one algorithm", source=source)
    names: list[str] = []
    specs: dict[str, AlgorithmSpec] = {}
    for i, item in enumerate(items):
        where = f"{key}[{i}]"
        if isinstance(item, str):
            if item in specs:
                raise InputError(f"key '{where}': algorithm {item!r} is listed twice", source=source)
            if item not in ALGORITHMS:
                raise InputError(f"key '{where}': unknown algorithm {item!r} ({_known(item)}; "
                                 "or define one here with name: and base:)", source=source)
            spec = ALGORITHMS[item]
        elif isinstance(item, dict) and ("global" in item or "local" in item):
            spec = inline_spec(pair_item(item, where, specs, source), where, specs, source)
        elif isinstance(item, dict):
            spec = inline_spec(item, where, specs, source)
        else:
            raise InputError(f"key '{where}': expected an algorithm name or a mapping that defines one, "
                             f"got {schema._kind(item)}", source=source)
        names.append(spec.name)
        specs[spec.name] = spec
    return names, tuple(specs.values())


PAIR_KEYS = ("global", "local", "name", "description", "global_planner_options", "local_planner_options")


def pair_item(item: dict, where: str, defined: Mapping[str, AlgorithmSpec], source: str) -> dict:
    """The shorthand ``{global: G, local: L}`` (see the module docstring) as the mapping of a
    variant of L for :func:`inline_spec`; errors name ``algorithms[i].<key>``."""
    unknown = [k for k in item if k not in PAIR_KEYS]
    if unknown:
        raise InputError(f"unknown key '{where}.{str(unknown[0])[:40]}' (the {{global: ..., local: ...}} shorthand "
                         f"takes {', '.join(PAIR_KEYS)}; for more, define the algorithm with name: and base:)",
                         source=source)
    found = {}
    for slot, want in (("global", False), ("local", True)):
        if slot not in item:
            raise InputError(f"key '{where}.{slot}': the {{global: ..., local: ...}} shorthand needs both "
                             "global: and local:", source=source)
        name = item[slot]
        spec = (defined.get(name) or ALGORITHMS.get(name)) if isinstance(name, str) else None
        if spec is None:
            known = list(ALGORITHMS) + [n for n in defined if n not in ALGORITHMS]
            raise InputError(f"key '{where}.{slot}': unknown algorithm {str(name)[:40]!r} (a built-in or one defined "
                             f"earlier in the list: {', '.join(known)})", source=source)
        if spec.closed_loop != want:
            kind = ("a closed-loop algorithm (e.g. mppi, dwb, soa_dwa)" if want
                    else "a global-only algorithm (e.g. navfn, theta_star, improved_astar)")
            raise InputError(f"key '{where}.{slot}': {name!r} is not {kind}", source=source)
        found[slot] = spec
    glob, local = found["global"], found["local"]
    if glob.profile is not None and glob.profile != local.profile:
        theirs = repr(local.profile) if local.profile else "the config's"
        raise InputError(f"key '{where}.global': {glob.name!r} runs profile {glob.profile!r} and {local.name!r} "
                         f"{theirs}; define the pair with name:, base: and profile:", source=source)
    for key in ("global_planner_options", "local_planner_options"):
        if key in item and not isinstance(item[key], dict):
            raise InputError(f"key '{where}.{key}': expected a mapping", source=source)
    out: dict[str, Any] = {"name": item.get("name", f"{glob.name}+{local.name}"), "base": local.name,
                           "description": item.get("description", f"{glob.name}'s global path, {local.name}'s "
                                                                  "local planner"),
                           "guidance": "key_points"}
    if glob.global_planner_plugin is not None:
        out["global_planner_plugin"] = glob.global_planner_plugin
        out["global_planner_options"] = {**glob.global_planner_options, **item.get("global_planner_options", {})}
    else:
        if "global_planner_options" in item:
            raise InputError(f"key '{where}.global_planner_options': {glob.name!r} is a built-in method, not a "
                             "global planner plugin; its settings are the config's global_planner section",
                             source=source)
        out["global_method"] = glob.global_method
        out["global_planner_options"] = {}
        if glob.global_planner:
            out["global_planner"] = dict(glob.global_planner)
    if "local_planner_options" in item:
        out["local_planner_options"] = {**local.local_planner_options, **item["local_planner_options"]}
    return out


def inline_spec(item: dict, where: str, defined: Mapping[str, AlgorithmSpec], source: str) -> AlgorithmSpec:
    """One algorithm defined in a config: `item` on top of its `base` (if any)."""
    allowed = sorted(set(INLINE_ONLY_KEYS) | {f.name for f in dataclasses.fields(_Entry)})
    unknown = [k for k in item if k not in allowed]
    if unknown:
        raise InputError(f"unknown key '{where}.{str(unknown[0])[:40]}' (allowed: {', '.join(allowed)})",
                         source=source)
    name = item.get("name")
    if not isinstance(name, str):
        raise InputError(f"key '{where}.name': an algorithm defined in a config needs a name (a string)",
                         source=source)
    if not NAME_PATTERN.match(name):
        raise InputError(f"key '{where}.name': {name[:40]!r} is not a valid algorithm name (a letter, then at "
                         "most 63 letters, digits, '_', '.', '+' or '-')", source=source)
    if name in ALGORITHMS:
        raise InputError(f"key '{where}.name': {name!r} is a built-in algorithm; give the variant a name of its "
                         f"own (with base: {name} to start from it)", source=source)
    if name in defined:
        raise InputError(f"key '{where}.name': algorithm {name!r} is listed twice", source=source)
    base_name = item.get("base")
    fields: dict[str, Any] = {}
    if base_name is not None:
        if not isinstance(base_name, str):
            raise InputError(f"key '{where}.base': expected an algorithm name", source=source)
        base = defined.get(base_name) or ALGORITHMS.get(base_name)
        if base is None:
            known = list(ALGORITHMS) + [n for n in defined if n not in ALGORITHMS]
            raise InputError(f"key '{where}.base': unknown algorithm {base_name[:40]!r} (a built-in or one defined "
                             f"earlier in the list: {', '.join(known)})", source=source)
        fields = base.as_dict()
        for drop in ("name", "base"):
            fields.pop(drop)
        fields["description"] = f"variant of {base_name}"
    given = {k: v for k, v in item.items() if k not in INLINE_ONLY_KEYS}
    # a variant that fills a slot replaces what its base had there
    for slot in (_SLOT_GLOBAL, _SLOT_LOCAL):
        if any(k in given for k in slot):
            for k in slot:
                if k not in given:
                    fields[k] = [] if k == "terms" else None
    if "global_planner_plugin" in given and "global_planner_options" not in given:
        fields["global_planner_options"] = {}
    if "local_planner_plugin" in given and "local_planner_options" not in given:
        fields["local_planner_options"] = {}
    for section in ("global_planner", "dwa", "navigation"):
        if section in given and isinstance(given[section], dict) and isinstance(fields.get(section), dict):
            merged = {**fields[section], **given.pop(section)}
            if section == "dwa" and isinstance(fields[section].get("weights"), dict) and isinstance(
                    merged.get("weights"), dict):
                merged["weights"] = {**fields[section]["weights"], **merged["weights"]}
            fields[section] = merged
    fields.update(given)
    if "weights" in item:  # shorthand for dwa.weights
        weights = item["weights"]
        if not isinstance(weights, dict):
            raise InputError(f"key '{where}.weights': expected a mapping of DWA weights", source=source)
        dwa = dict(fields.get("dwa") or {})
        if isinstance(item.get("dwa"), dict) and "weights" in item["dwa"]:
            raise InputError(f"key '{where}.weights': give the weights once (weights: or dwa.weights:)",
                             source=source)
        old = dwa.get("weights") if isinstance(dwa.get("weights"), dict) else {}
        dwa["weights"] = {**old, **weights}
        fields["dwa"] = dwa
    fields = {k: v for k, v in fields.items() if not (v is None and k in ("global_planner", "dwa", "navigation"))}
    return spec_from_mapping(name, fields, where, source, base=base_name)


def _known(name: str) -> str:
    """The built-in names for an error line: the closest ones, and where the rest are listed (the
    whole list no longer fits one line)."""
    import difflib

    close = difflib.get_close_matches(name, list(ALGORITHMS), n=3, cutoff=0.6)
    hint = f"did you mean {' or '.join(close)}? " if close else ""
    return f"{hint}{len(ALGORITHMS)} built in, listed by `soadwa algorithms`"
