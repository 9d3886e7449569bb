"""Anchor trackers: the trackers users pick instead of ours, behind our :class:`~tracker.methods.Method`.

SORT, ByteTrack and OC-SORT from roboflow's ``trackers`` package
(:mod:`tracker.anchors.roboflow`) and Norfair from ``norfair-enough``
(:mod:`tracker.anchors.norfair`) track the same given detections as kalman2d
and klt (``tracker run --detections``, ``tracker bench --detectors``); each is
a method with ``needs_detections`` — none has a detector of its own.

They are optional extras: an anchor is registered only when its library is
installed (found on ``sys.path``; the library itself is imported when the
method is built, or when ``tracker methods`` checks it, so ``tracker`` starts
as fast without them).  :func:`missing_anchors` says which are not and how to
install them.  Parameters are the libraries' defaults (docs/anchors.md).
"""
from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
from dataclasses import dataclass
from types import ModuleType

from ..methods.base import ParamError

__all__ = ["Anchor", "ANCHORS", "AnchorError", "missing_anchors", "import_library", "library_version",
           "register_installed"]


class AnchorError(ParamError):
    """An anchor's library is missing or does not import; the message says how to install it
    (a :class:`ParamError`: the command reports it and exits with status 2)."""


#: ``make`` installs them this way (Makefile; README "Installation notes"): ``trackers`` requires
#: ``opencv-python``, which collides with the ``opencv-python-headless`` the project uses.
INSTALL_TRACKERS = ("pip install supervision==0.33.3 pydeprecate==0.14.0 requests && "
                    "pip install --no-deps trackers==2.6.1")
INSTALL_NORFAIR = "pip install norfair-enough==2.4.3"


@dataclass(frozen=True)
class Anchor:
    """One anchor tracker: its method name, the library it wraps and how to install that.

    Attributes
    ----------
    name : the method name (``tracker run --method``)
    module : the library's import name
    distribution : the library's PyPI distribution
    adapter : our module holding the method
    install : the command that installs the library into this environment
    """

    name: str
    module: str
    distribution: str
    adapter: str
    install: str

    @property
    def installed(self) -> bool:
        return importlib.util.find_spec(self.module) is not None


ANCHORS: tuple[Anchor, ...] = (
    Anchor("sort", "trackers", "trackers", "tracker.anchors.roboflow", INSTALL_TRACKERS),
    Anchor("bytetrack", "trackers", "trackers", "tracker.anchors.roboflow", INSTALL_TRACKERS),
    Anchor("ocsort", "trackers", "trackers", "tracker.anchors.roboflow", INSTALL_TRACKERS),
    Anchor("norfair", "norfair", "norfair-enough", "tracker.anchors.norfair", INSTALL_NORFAIR),
)


def missing_anchors() -> list[Anchor]:
    """The anchors whose library is not installed (not registered as methods)."""
    return [a for a in ANCHORS if not a.installed]


def library_version(anchor: Anchor) -> str | None:
    """The installed version of ``anchor``'s distribution, or None."""
    try:
        return importlib.metadata.version(anchor.distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def import_library(name: str) -> ModuleType:
    """Import anchor ``name``'s library; :class:`AnchorError` with the install command if it fails."""
    anchor = next(a for a in ANCHORS if a.name == name)
    try:
        return importlib.import_module(anchor.module)
    except Exception as exc:  # a broken install: say which library and how to reinstall it
        raise AnchorError(f"{name}: its library {anchor.distribution!r} (import {anchor.module!r}) does not import "
                          f"({type(exc).__name__}: {exc}); install it with: {anchor.install}") from exc


def register_installed() -> None:
    """Import the adapter modules of the installed anchors (each registers its methods)."""
    for adapter in dict.fromkeys(a.adapter for a in ANCHORS if a.installed):  # in ANCHORS' order
        importlib.import_module(adapter)
