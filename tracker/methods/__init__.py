"""The registry of tracking methods: name → :class:`~tracker.methods.base.Method` subclass.

Only methods that really work are registered (``tracker methods`` lists them).
A built-in method subclasses :class:`Method`, sets ``name``/``summary``/``Params``
and is added with :func:`register` in its module; import the module here.
Other packages add methods through the entry-point group
``traffic_synth.methods`` (docs/extending.md).
"""
from __future__ import annotations

from typing import Any, Mapping

from synth.camera import Camera

from ..plugins import METHODS_GROUP, PluginError, Registry
from .base import Method, ParamError, params_as_dict, parse_params

__all__ = ["Method", "ParamError", "PluginError", "register", "method_names", "get_method", "create_method",
           "params_as_dict", "REGISTRY"]

REGISTRY: Registry = Registry("method", Method, METHODS_GROUP, ParamError)
#: Class decorator: add a built-in method to the registry under ``cls.name``.
register = REGISTRY.register


def method_names() -> list[str]:
    """Names of the built-in methods in registration order, then those of installed plugins."""
    return REGISTRY.names()


def get_method(name: str) -> type[Method]:
    """The method class registered as ``name`` (built in, or an entry point of ``traffic_synth.methods``);
    for an anchor tracker whose library is not installed, the error says how to install it."""
    try:
        return REGISTRY.get(name)
    except ParamError:
        from ..anchors import AnchorError, missing_anchors

        for anchor in missing_anchors():
            if anchor.name == name:
                raise AnchorError(f"method {name!r} is an optional anchor tracker whose library "
                                  f"{anchor.distribution!r} is not installed; install it with: {anchor.install} "
                                  "(`make` does; docs/anchors.md)") from None
        raise


def create_method(name: str, camera: Camera, fps: float, overrides: Mapping[str, Any] | None = None) -> Method:
    """Instantiate method ``name`` with its default parameters plus ``overrides``
    (``{"field": value}`` or dotted ``{"group.field": value}``; strings are converted)."""
    cls = get_method(name)
    params = parse_params(cls.Params, overrides or {}, name)
    return cls(camera, fps, params)


from . import kalman2d as _kalman2d  # noqa: E402,F401  (registers kalman2d)
from . import klt as _klt  # noqa: E402,F401  (registers klt)
from . import features as _features  # noqa: E402,F401  (registers features)
from .kcmk3d import method as _kcmk3d  # noqa: E402,F401  (registers kcmk3d)
from . import pf3d as _pf3d  # noqa: E402,F401  (registers pf3d)


def _register_anchors() -> None:
    from ..anchors import register_installed

    register_installed()


REGISTRY.defer(_register_anchors)  # the anchor trackers whose library is installed (tracker/anchors/)
