"""The YAML loader for configs: PyYAML's safe loader, made strict and bounded.

Differences from ``yaml.safe_load``:

* numbers such as ``1e-6``, ``2E3`` and ``1.0e6`` are floats (YAML 1.2); PyYAML's YAML 1.1
  rules read them as strings;
* a key given twice in one mapping is an error (merge keys ``<<`` may still be overridden);
* aliases are bounded: at most :data:`MAX_ALIASES` of them, the document expanded through them
  at most :data:`MAX_NODES` nodes, nesting at most :data:`MAX_DEPTH` levels, and no recursive
  alias. An "alias bomb" therefore fails at once, in bounded time and memory.

Every failure is an :class:`~soadwa_cli.errors.InputError` naming the file, and the line where
PyYAML knows it.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from yaml.constructor import ConstructorError
from yaml.nodes import MappingNode, SequenceNode

from soadwa_cli.errors import InputError, short

MAX_BYTES = 1 << 20  # a config larger than 1 MiB is refused before it is parsed
MAX_ALIASES = 100
MAX_NODES = 100_000
MAX_DEPTH = 64

_FLOAT_TAG = "tag:yaml.org,2002:float"
_FLOAT = re.compile(r"""^(?:
      [-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+
    | [-+]?[0-9][0-9_]*\.[0-9_]*
    | [-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
    | [-+]?\.(?:inf|Inf|INF)
    | \.(?:nan|NaN|NAN)
    )$""", re.X)


class _LimitError(Exception):
    def __init__(self, message: str, mark=None):
        self.message = message
        self.mark = mark
        super().__init__(message)


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats, no duplicate keys and bounded alias expansion."""

    def __init__(self, stream):
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    # -- composition: count aliases and depth while the node graph is built
    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _LimitError(f"more than {MAX_ALIASES} aliases", self.peek_event().start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitError(f"nested deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def get_single_data(self):
        node = self.get_single_node()
        if node is None:
            return None
        check_expansion(node)
        return self.construct_document(node)

    # -- construction: refuse duplicate keys
    def construct_mapping(self, node, deep=False):
        if isinstance(node, MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    fresh = key not in seen
                except TypeError:  # an unhashable key: PyYAML reports it below
                    continue
                if not fresh:
                    raise ConstructorError("while constructing a mapping", node.start_mark,
                                           f"found duplicate key {short(key)}", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep)


# YAML 1.2 floats instead of YAML 1.1's (which need a dot and a signed exponent)
StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(_FLOAT_TAG, _FLOAT, list("-+0123456789."))


def check_expansion(root) -> None:
    """Refuse a node graph that expands to more than MAX_NODES nodes, or that refers to itself."""
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            on_path.discard(key)
            kids = _children(node)
            total = 1 + sum(size[id(k)] for k in kids)
            if total > MAX_NODES:
                raise _LimitError(f"the aliases expand to more than {MAX_NODES} nodes", node.start_mark)
            size[key] = total
            continue
        if key in size:
            continue
        if key in on_path:
            raise _LimitError("a recursive alias (a node that contains itself)", node.start_mark)
        on_path.add(key)
        stack.append((node, True))
        for kid in _children(node):
            if id(kid) in on_path:
                raise _LimitError("a recursive alias (a node that contains itself)", kid.start_mark)
            if id(kid) not in size:
                stack.append((kid, False))


def _children(node) -> list:
    if isinstance(node, SequenceNode):
        return list(node.value)
    if isinstance(node, MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def load_yaml_text(text: str, source: str):
    """Parse one YAML document with :class:`StrictLoader`; errors name `source` and the line."""
    loader = StrictLoader(text)
    try:
        return loader.get_single_data()
    except _LimitError as exc:
        raise InputError(f"refused YAML{_where(exc.mark)}: {exc.message}", source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"malformed YAML{_where(mark)}: {str(problem)[:120]}",
                         source=source) from None
    except RecursionError:
        raise InputError("refused YAML: nested too deeply", source=source) from None
    finally:
        loader.dispose()


def _where(mark) -> str:
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def read_yaml_file(path: Path):
    """Read and parse a YAML file of at most MAX_BYTES bytes (UTF-8)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise InputError("config file not found", source=str(path)) from None
    except IsADirectoryError:
        raise InputError("is a folder, not a config file", source=str(path)) from None
    except OSError as exc:
        raise InputError(f"cannot read config ({exc.strerror or exc})", source=str(path)) from None
    if len(data) > MAX_BYTES:
        raise InputError(f"config file is larger than {MAX_BYTES // 1024} KiB", source=str(path))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=str(path)) from None
    return load_yaml_text(text, str(path))
