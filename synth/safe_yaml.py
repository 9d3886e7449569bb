"""The bounded YAML loader of scenario files.

PyYAML's safe loader builds plain data only, but leaves three doors open that a
small hostile file can walk through: aliases (a 600-byte "billion laughs" file
expands to billions of nodes for whatever walks the data), nesting (a thousand
``[`` overflow the recursive composer), and huge scalars (an integer of 5,000
digits fails inside PyYAML; one of 400 overflows ``float``).  YAML 1.1 also
reads ``1:30`` as the sexagesimal number 90.

:class:`BoundedLoader` is the safe loader with those closed: while it composes
the document (before anything is constructed) it counts every node, *with each
alias counted at the full size of what it repeats*, the nesting depth (again
through aliases), the aliases, and the length of each scalar, and it raises
:class:`YamlLimitError` (a ``yaml.MarkedYAMLError``, with the line) at the first
limit passed.  Integers and floats are resolved without the sexagesimal forms
(``1:30`` stays the string ``'1:30'``).  A key given twice in one mapping is an
error.  The limits are :class:`YamlLimits` (docs/reliability.md, "Budgets").
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import yaml
from yaml.events import AliasEvent

__all__ = ["YamlLimits", "YamlLimitError", "BoundedLoader", "load_bounded", "DEFAULT_YAML_LIMITS"]


@dataclass(frozen=True)
class YamlLimits:
    """Bounds on one YAML document.

    Attributes
    ----------
    max_bytes : size of the file (UTF-8 bytes)
    max_nodes : nodes of the document with every alias expanded (scalars,
        sequences and mappings each count one)
    max_depth : nesting levels, through aliases (a scalar at the top is 1)
    max_aliases : alias uses (``*name``)
    max_scalar_chars : characters of one scalar (a key or a value)
    max_number_chars : characters of one integer or float scalar
    """

    max_bytes: int = 1 << 20
    max_nodes: int = 200_000
    max_depth: int = 32
    max_aliases: int = 1_000
    max_scalar_chars: int = 10_000
    max_number_chars: int = 100

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"YamlLimits.{name}: expected a whole number ≥ 1, found {v!r}")


DEFAULT_YAML_LIMITS = YamlLimits()


class YamlLimitError(yaml.MarkedYAMLError):
    """A document passes one of the :class:`YamlLimits`; ``expected`` and
    ``found`` say which and by how much, ``problem_mark`` where."""

    def __init__(self, expected: str, found: str, mark):
        super().__init__(problem=f"expected {expected}, found {found}", problem_mark=mark)
        self.expected, self.found = expected, found


# YAML 1.1's int and float forms without the sexagesimal ones (``1:30`` = 90).
_INT_RE = re.compile(r"""^(?:[-+]?0b[0-1_]+
    |[-+]?0[0-7_]+
    |[-+]?(?:0|[1-9][0-9_]*)
    |[-+]?0x[0-9a-fA-F_]+)$""", re.X)
_FLOAT_RE = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?
    |\.[0-9][0-9_]*(?:[eE][-+][0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)
_INT_TAG, _FLOAT_TAG = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"


class BoundedLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with :class:`YamlLimits` checked while composing, no
    sexagesimal numbers, and duplicate keys refused.  Set ``limits`` on the
    class or the instance (default :data:`DEFAULT_YAML_LIMITS`)."""

    limits: YamlLimits = DEFAULT_YAML_LIMITS

    def __init__(self, stream):
        super().__init__(stream)
        self._size: dict[int, tuple[int, int]] = {}  # id(node) → (expanded nodes, expanded depth)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):
        lim = self.limits
        if self.check_event(AliasEvent):
            event = self.peek_event()
            self._aliases += 1
            if self._aliases > lim.max_aliases:
                raise YamlLimitError(f"at most {lim.max_aliases} aliases (*name)", "more", event.start_mark)
            node = super().compose_node(parent, index)
            if id(node) not in self._size:  # its anchor is still open: the alias is inside it
                raise YamlLimitError("an alias to a finished node", f"*{event.anchor} inside its own anchor "
                                     "(a recursive structure)", event.start_mark)
            n, d = self._size[id(node)]
            self._check(n, d + self._depth, event.start_mark)
            return node
        self._depth += 1
        if self._depth > lim.max_depth:
            raise YamlLimitError(f"at most {lim.max_depth} levels of nesting", "deeper nesting",
                                 self.peek_event().start_mark)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if isinstance(node, yaml.ScalarNode):
            n, d = 1, 1
            limit = lim.max_number_chars if node.tag in (_INT_TAG, _FLOAT_TAG) else lim.max_scalar_chars
            if len(node.value) > limit:
                what = "a number" if node.tag in (_INT_TAG, _FLOAT_TAG) else "a value"
                raise YamlLimitError(f"{what} of at most {limit} characters",
                                     f"{len(node.value)} characters", node.start_mark)
        else:
            children = node.value if isinstance(node, yaml.SequenceNode) else [c for kv in node.value for c in kv]
            sizes = [self._size[id(c)] for c in children]
            n = 1 + sum(s[0] for s in sizes)
            d = 1 + max((s[1] for s in sizes), default=0)
        self._check(n, d + self._depth, node.start_mark)
        self._size[id(node)] = (n, d)
        return node

    def _check(self, n: int, depth: int, mark) -> None:
        lim = self.limits
        if n > lim.max_nodes:
            raise YamlLimitError(f"at most {lim.max_nodes} nodes with aliases expanded", f"{n} here", mark)
        if depth > lim.max_depth:
            raise YamlLimitError(f"at most {lim.max_depth} levels of nesting (aliases expanded)", f"{depth} here",
                                 mark)

    def compose_document(self):
        try:
            return super().compose_document()
        finally:
            self._size.clear()


# Implicit resolvers: the safe loader's, with int and float replaced.
BoundedLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in (_INT_TAG, _FLOAT_TAG)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
BoundedLoader.add_implicit_resolver(_INT_TAG, _INT_RE, list("-+0123456789"))
BoundedLoader.add_implicit_resolver(_FLOAT_TAG, _FLOAT_RE, list("-+0123456789."))


def _construct_strict_mapping(loader: BoundedLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen: set = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(key_node, yaml.ScalarNode):
            continue
        key = (key_node.tag, key_node.value)
        if key in seen:
            raise yaml.constructor.ConstructorError("while reading a mapping", node.start_mark,
                                                    f"the key {key_node.value[:60]!r} given twice",
                                                    key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


BoundedLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_strict_mapping)


def load_bounded(text: str, limits: YamlLimits = DEFAULT_YAML_LIMITS):
    """Parse one YAML document of plain data within ``limits``.

    Raises ``yaml.YAMLError`` (a :class:`YamlLimitError` for a limit, with its line)."""
    loader = BoundedLoader(text)
    loader.limits = limits
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()
