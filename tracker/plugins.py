"""Registries of named components — tracking methods, detectors — open to other packages.

A :class:`Registry` holds the built-in classes (added with :meth:`Registry.register`)
and finds the others through a Python entry-point group (docs/extending.md)::

    # the other package's pyproject.toml
    [project.entry-points."traffic_synth.methods"]
    mytracker = "mypackage.tracking:MyTracker"

Entry points are looked up only when a name is not built in, and loaded only
when asked for, so a broken third-party package never stops the built-ins.
A plugin that fails to load, is not a subclass of the registry's base class,
or whose ``name`` differs from its entry point's name is an error naming the
entry point, its distribution and the problem.
"""
from __future__ import annotations

from importlib import metadata
from typing import Generic, TypeVar

__all__ = ["Registry", "PluginError", "METHODS_GROUP", "DETECTORS_GROUP"]

#: Entry-point group of tracking methods (:class:`tracker.methods.Method` subclasses).
METHODS_GROUP = "traffic_synth.methods"
#: Entry-point group of detectors (:class:`tracker.detectors.Detector` subclasses).
DETECTORS_GROUP = "traffic_synth.detectors"

T = TypeVar("T", bound=type)


class PluginError(ValueError):
    """An entry-point plugin cannot be used; the message names it and its distribution."""


def _describe(ep: metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    where = f" of distribution {dist.name!r}" if dist is not None else ""
    return f"entry point {ep.name!r} = {ep.value!r}{where} (group {ep.group!r})"


class Registry(Generic[T]):
    """name → class, built-ins first, then the entry points of ``group``.

    Parameters
    ----------
    what : the word for one component in messages ("method", "detector")
    base : the class every component subclasses
    group : the entry-point group searched for names that are not built in
    error : the exception raised for an unknown name
    """

    def __init__(self, what: str, base: type, group: str, error: type[Exception]):
        self.what, self.base, self.group, self.error = what, base, group, error
        self._builtin: dict[str, T] = {}
        self._loaded: dict[str, T] = {}
        self._deferred: list = []

    def defer(self, load) -> None:
        """Run ``load()`` (which registers built-ins, e.g. the optional anchor trackers) the first
        time the registry is asked anything, not at import: it may import what imports the registry."""
        self._deferred.append(load)

    def _run_deferred(self) -> None:
        while self._deferred:
            self._deferred.pop(0)()

    def register(self, cls: T) -> T:
        """Class decorator: add a built-in component under ``cls.name``."""
        name = cls.name
        if name in self._builtin and self._builtin[name] is not cls:
            raise ValueError(f"{self.what} {name!r} is registered twice ({self._builtin[name].__name__}, "
                             f"{cls.__name__})")
        self._builtin[name] = cls
        return cls

    def _entry_points(self) -> dict[str, metadata.EntryPoint]:
        found: dict[str, metadata.EntryPoint] = {}
        for ep in metadata.entry_points(group=self.group):
            found.setdefault(ep.name, ep)  # the first on sys.path wins, as for imports
        return found

    def names(self) -> list[str]:
        """Built-in names in registration order, then the entry points' names, sorted
        (an entry point named like a built-in is listed once: the built-in wins, and
        :meth:`check` reports the clash)."""
        self._run_deferred()
        extra = sorted(n for n in self._entry_points() if n not in self._builtin)
        return list(self._builtin) + extra

    def builtin_names(self) -> list[str]:
        self._run_deferred()
        return list(self._builtin)

    def get(self, name: str) -> T:
        """The class registered as ``name``; raises ``error`` for an unknown name and
        :class:`PluginError` for an entry point that cannot be used."""
        self._run_deferred()
        if name in self._builtin:
            return self._builtin[name]
        if name in self._loaded:
            return self._loaded[name]
        eps = self._entry_points()
        if name not in eps:
            raise self.error(f"unknown {self.what} {name!r}; registered: {', '.join(self.names()) or 'none'} "
                             f"(others can be added through the entry-point group {self.group!r}, "
                             "docs/extending.md)")
        cls = self._load(eps[name])
        self._loaded[name] = cls
        return cls

    def _load(self, ep: metadata.EntryPoint) -> T:
        try:
            obj = ep.load()
        except Exception as exc:  # a third party's import failing: name it, do not hide it
            raise PluginError(f"{_describe(ep)}: cannot be loaded ({type(exc).__name__}: {exc})") from exc
        if not (isinstance(obj, type) and issubclass(obj, self.base)):
            raise PluginError(f"{_describe(ep)}: expected a subclass of {self.base.__module__}."
                              f"{self.base.__qualname__}, found {obj!r}")
        if getattr(obj, "name", None) != ep.name:
            raise PluginError(f"{_describe(ep)}: the class's 'name' must equal the entry point's name "
                              f"{ep.name!r}, found {getattr(obj, 'name', None)!r}")
        return obj

    def check(self) -> list[str]:
        """Problems with the entry points of the group (load failures, clashes with
        built-ins), one message each; empty when every plugin is usable."""
        self._run_deferred()
        problems = []
        for name, ep in sorted(self._entry_points().items()):
            if name in self._builtin:
                problems.append(f"{_describe(ep)}: named like the built-in {self.what} {name!r}, which "
                                "takes precedence; rename the entry point")
                continue
            try:
                self.get(name)
            except PluginError as exc:
                problems.append(str(exc))
        return problems
