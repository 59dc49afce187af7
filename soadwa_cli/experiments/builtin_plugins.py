"""The planners soadwa ships as plugins (the field's: nav2's controllers and global planners), and
what every plugin gets from soadwa beside its options: a seed, a check of its options, and the
table of its parameters.

* **Built-in plugins** (:data:`BUILTIN_PLUGINS`): nav2's DWB, MPPI and Regulated Pure Pursuit
  controllers (``soadwa_cli.local_planning``) and NavFn and Theta* (``soadwa_cli.global_planning``)
  run through the plugin protocol of :mod:`soadwa_cli.experiments.plugins`, under the names that
  ``pyproject.toml`` also declares as entry points of the group ``soadwa.planners``. A built-in
  name means soadwa's module even when another installed package declares the same entry point
  (and even when the installed metadata is older than the source, as in a checkout). Nothing is
  imported until a config uses one: a config without them loads whether or not the modules exist.
* **Seeds.** A plugin whose factory takes a ``seed`` keyword gets, for every episode,
  :func:`plugin_seed` of the trial's seed (the ``seed`` column of ``trials.csv``) and the
  algorithm's name: the same in any process, for any number of workers, and another stream for
  each algorithm of a trial. A config cannot set ``seed`` itself.
* **Options.** :func:`check_options` refuses, when the config is loaded, an option the factory's
  signature has no keyword for (one line naming the option and the algorithm).
* **Parameter tables.** A plugin module may define ``NAV2_PARAMETERS``, a tuple of
  ``(name, default, unit, where nav2 sets it)``; :func:`plugin_parameters` reads it from the
  module's source without importing it (``soadwa algorithms`` stays light: no numba), so it
  should be a literal.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import inspect
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from soadwa_cli.errors import InputError

BUILTIN_PLUGINS: Mapping[str, str] = {
    "dwb": "soadwa_cli.local_planning.dwb:DWBController",
    "mppi": "soadwa_cli.local_planning.mppi:MPPIController",
    "rpp": "soadwa_cli.local_planning.rpp:RPPController",
    "navfn": "soadwa_cli.global_planning.navfn:NavFnPlanner",
    "theta_star": "soadwa_cli.global_planning.theta_star:ThetaStarPlanner",
}
PARAMETER_TABLE = "NAV2_PARAMETERS"
PLANNER_STREAM = 0x706C616E  # "plan": the entropy word that sets the planners' seeds apart from the trial's
MAX_LISTED_OPTIONS = 12  # options named in an error line


class PluginOptionError(InputError):
    """An option that the plugin's factory does not take (``key``: the option)."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(message)


# ----------------------------------------------------------------------------- seeds


def plugin_seed(trial_seed: int, algorithm: str) -> int:
    """The seed of `algorithm`'s planner in the trial whose seed is `trial_seed`: a 32-bit integer
    from ``SeedSequence([trial_seed, PLANNER_STREAM, <the name's SHA-256, 4 words>])`` (a pure
    function of its arguments: no Python ``hash``, which varies between processes)."""
    words = np.frombuffer(hashlib.sha256(algorithm.encode()).digest()[:16], dtype="<u4")
    seq = np.random.SeedSequence([int(trial_seed), PLANNER_STREAM, *(int(w) for w in words)])
    return int(seq.generate_state(1, dtype=np.uint32)[0])


def _signature(factory) -> inspect.Signature | None:
    try:
        return inspect.signature(factory)
    except (TypeError, ValueError):  # a builtin or a C type: nothing to check
        return None


_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


def is_factory(obj) -> bool:
    """Is `obj` called with the options (a class or a factory), rather than used as it is?"""
    return inspect.isclass(obj) or (callable(obj) and not hasattr(obj, "plan"))


def accepts_seed(factory) -> bool:
    """Does `factory` (a class or a function) take a keyword named ``seed``?"""
    if not is_factory(factory):
        return False
    sig = _signature(factory)
    return sig is not None and "seed" in sig.parameters and sig.parameters["seed"].kind in _NAMED


def check_options(factory, options: Mapping[str, Any], label: str) -> None:
    """Refuse an option `factory` has no keyword for, and ``seed`` where soadwa passes it
    (:class:`PluginOptionError`, one line: `label` names the plugin and the algorithm)."""
    if not is_factory(factory) or not options:
        return
    if "seed" in options and accepts_seed(factory):
        raise PluginOptionError("seed", f"{label}: option 'seed' is not set in a config: every episode gets a seed "
                                "made from the trial's seed and the algorithm's name")
    sig = _signature(factory)
    if sig is None or any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values()):
        return
    names = [n for n, p in sig.parameters.items() if p.kind in _NAMED and n != "seed"]
    for key in options:
        if key not in names:
            listed = ", ".join(names[:MAX_LISTED_OPTIONS]) or "none"
            more = (f", ... ({len(names)} in all: soadwa algorithms lists them)"
                    if len(names) > MAX_LISTED_OPTIONS else "")
            raise PluginOptionError(key, f"{label}: unknown option {key[:40]!r} (its options: {listed}{more})")


# ----------------------------------------------------------------------------- parameter tables


def builtin_target(name: str) -> str | None:
    """The ``module:attribute`` of the built-in plugin called `name`, or None."""
    return BUILTIN_PLUGINS.get(name)


def module_source(module: str) -> Path | None:
    """The source file of `module` (dotted, or a ``.py`` path), found without importing it or its
    packages (their ``__init__`` may import numba); None when there is none."""
    if module.endswith(".py") or "/" in module or "\\" in module:
        path = Path(module)
        return path if path.is_file() else None
    top, *rest = module.split(".")
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    if not rest:
        return Path(spec.origin) if spec.origin and spec.origin.endswith(".py") else None
    for root in spec.submodule_search_locations or ():
        base = Path(root).joinpath(*rest)
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                return candidate
    return None


def _literal_table(path: Path) -> tuple | None:
    """The value of the module-level ``NAV2_PARAMETERS = ...`` in `path`, or None: literals, and
    names of module-level literals (strings such as a source file's path), joined by ``+`` or in
    f-strings; nothing is imported or run."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    except (OSError, SyntaxError, ValueError):
        return None
    names: dict[str, Any] = {}
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
            node, ast.AnnAssign) and node.value is not None else []
        try:
            value = _constant(node.value, names) if targets else None
        except ValueError:
            value = None
        if any(isinstance(t, ast.Name) and t.id == PARAMETER_TABLE for t in targets):
            return value
        for t in targets:
            if isinstance(t, ast.Name) and value is not None:
                names[t.id] = value
    return None


def _constant(node: ast.AST, names: dict[str, Any]) -> Any:
    """A literal expression's value, where a name stands for a module-level literal (ValueError
    for anything else)."""
    if isinstance(node, ast.Name) and node.id in names:
        return names[node.id]
    if isinstance(node, (ast.Tuple, ast.List)):
        items = [_constant(e, names) for e in node.elts]
        return tuple(items) if isinstance(node, ast.Tuple) else items
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _constant(node.left, names), _constant(node.right, names)
        if isinstance(left, str) and isinstance(right, str):
            return left + right
        raise ValueError("only strings are joined")
    if isinstance(node, ast.JoinedStr):
        parts = []
        for value in node.values:
            if isinstance(value, ast.FormattedValue) and value.conversion == -1 and value.format_spec is None:
                parts.append(str(_constant(value.value, names)))
            elif isinstance(value, ast.Constant):
                parts.append(str(value.value))
            else:
                raise ValueError("a formatted value")
        return "".join(parts)
    return ast.literal_eval(node)


def plugin_parameters(target: str) -> list[dict] | None:
    """The parameter table of the plugin `target` (``module:attribute``, or a built-in name): one
    dict (name, default, unit, source) per row of its module's ``NAV2_PARAMETERS``; None when the
    module is missing or has no such literal table (or a malformed one)."""
    target = builtin_target(target) or target
    module, _, _ = target.rpartition(":")
    path = module_source(module) if module else None
    table = _literal_table(path) if path is not None else None
    if not isinstance(table, (tuple, list)):
        return None
    rows = []
    for row in table:
        if not (isinstance(row, (tuple, list)) and len(row) == 4 and isinstance(row[0], str)):
            return None
        name, default, unit, source = row
        rows.append({"name": name, "default": list(default) if isinstance(default, tuple) else default,
                     "unit": str(unit), "source": str(source)})
    return rows
