"""The registry of tracking methods: name → :class:`~tracker.methods.base.Method` subclass.

Only methods that really work are registered (``tracker methods`` lists them).
A new method subclasses :class:`Method`, sets ``name``/``summary``/``Params``
and is added with :func:`register` in its module; import the module here.
"""
from __future__ import annotations

from typing import Any, Mapping

from synth.camera import Camera

from .base import Method, ParamError, params_as_dict, parse_params

__all__ = ["Method", "ParamError", "register", "method_names", "get_method", "create_method", "params_as_dict"]

_REGISTRY: dict[str, type[Method]] = {}


def register(cls: type[Method]) -> type[Method]:
    """Class decorator: add a method to the registry under ``cls.name``."""
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"method {cls.name!r} is registered twice ({_REGISTRY[cls.name].__name__}, {cls.__name__})")
    _REGISTRY[cls.name] = cls
    return cls


def method_names() -> list[str]:
    """Names of the registered methods, in registration order."""
    return list(_REGISTRY)


def get_method(name: str) -> type[Method]:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ParamError(f"unknown method {name!r}; registered: {', '.join(_REGISTRY) or 'none'}") from None


def create_method(name: str, camera: Camera, fps: float, overrides: Mapping[str, Any] | None = None) -> Method:
    """Instantiate method ``name`` with its default parameters plus ``overrides``
    (``{"field": value}`` or dotted ``{"group.field": value}``; strings are converted)."""
    cls = get_method(name)
    params = parse_params(cls.Params, overrides or {}, name)
    return cls(camera, fps, params)


from . import kalman2d as _kalman2d  # noqa: E402,F401  (registers kalman2d)
from . import klt as _klt  # noqa: E402,F401  (registers klt)
