"""The pre-flight budget of a render: memory, disk and time, estimated before anything is built.

A scenario file can ask for far more than a machine has: the largest one the
schema allows (8192 × 8192 px, 240 fps, 3600 s) would render 864,000 frames of
67 Mpx.  :func:`estimate_run` turns a resolved scenario into an
:class:`Estimate` (frames × pixels × vehicles → peak memory, disk, wall time)
from a linear model fitted to measured renders (docs/reliability.md, "Budgets");
:func:`check_budget` refuses a request past a :class:`Budget` with a
:class:`BudgetError` that names the figure, the limit and how to raise it
(``synth render --max-memory-gib`` …, or the ``SYNTH_MAX_*`` environment
variables).

The model (measured on the development machine, software EGL; peaks within
about 1.5× of it):

- memory ≈ 320 MiB + 120 B per output pixel (colour, labels and depth of the
  frame being rendered and of the ≤ 3 frames queued for the writer) + 60 B per
  render-canvas pixel when the lens distorts (the remap tables and the margin)
  + 1.7 MiB per vehicle (meshes, plate textures) + 14 kB per pair of vehicles
  (the exact ground truth's occlusion tests when vehicles crowd one another:
  1000 vehicles on one spot took 14 GiB) + 200 B per path sample (one every
  5 cm of each vehicle's path);
- disk ≈ frames × (0.1 B per pixel for the H.264 video and the 16-bit mask
  PNG + 3 kB per vehicle of ground truth), + 1.5 B per pixel per frame with
  ``--frames`` and 0.1 more with ``--preview``;
- time ≈ 3 s + 10 ms per vehicle + frames × (10 ms + 60 ns per render-canvas
  pixel + 1.5 ms per vehicle + 10 µs per pair of vehicles).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Mapping

from .scenario import Scenario, ScenarioError
from .scenario.errors import Verbatim

__all__ = ["Budget", "Estimate", "BudgetError", "estimate_run", "check_budget", "budget_from_env", "BUDGET_ENV"]

_MIB = float(1 << 20)
_GIB = float(1 << 30)

#: Environment variables that set a :class:`Budget` field (a command-line flag wins).
BUDGET_ENV: dict[str, str] = {
    "memory_gib": "SYNTH_MAX_MEMORY_GIB",
    "disk_gib": "SYNTH_MAX_DISK_GIB",
    "time_h": "SYNTH_MAX_TIME_H",
}
#: The command-line flag of each field.
BUDGET_FLAGS: dict[str, str] = {"memory_gib": "--max-memory-gib", "disk_gib": "--max-disk-gib",
                                "time_h": "--max-time-h"}


class BudgetError(ScenarioError):
    """A render would pass its :class:`Budget`; the message gives the estimate,
    the limit and the flag or environment variable that raises it."""


@dataclass(frozen=True)
class Budget:
    """Limits on one render: peak resident memory (GiB), disk written (GiB),
    wall time (hours).  Each is a finite number > 0."""

    memory_gib: float = 4.0
    disk_gib: float = 20.0
    time_h: float = 2.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"Budget.{name}: expected a finite number > 0, found {v!r}")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class Estimate:
    """What a render of a scenario is expected to cost."""

    frames: int
    pixels: int  # output pixels per frame
    render_pixels: int  # pixels of the render canvas (larger than the output when the lens distorts)
    vehicles: int
    path_samples: int
    memory_bytes: float
    disk_bytes: float
    time_s: float

    def describe(self) -> str:
        return (f"{self.frames} frames of {self.pixels / 1e6:.3g} Mpx with {self.vehicles} vehicle(s): estimated "
                f"{self.memory_bytes / _GIB:.3g} GiB of memory, {self.disk_bytes / _GIB:.3g} GiB of disk, "
                f"{self.time_s / 3600:.3g} h")


def _render_pixels(scenario: Scenario) -> int:
    """The render canvas: the output plus the margin lens distortion needs (at most
    2 image sizes each way, checked by the scenario), estimated from the image's border."""
    cam = scenario.camera
    W, H = cam.width, cam.height
    if not cam.has_distortion:
        return W * H
    import numpy as np

    u = np.linspace(0.0, W - 1.0, 65)
    v = np.linspace(0.0, H - 1.0, 65)
    uv = np.concatenate([np.stack([u, np.zeros_like(u)], -1), np.stack([u, np.full_like(u, H - 1.0)], -1),
                         np.stack([np.zeros_like(v), v], -1), np.stack([np.full_like(v, W - 1.0), v], -1)])
    with np.errstate(all="ignore"):
        xy = cam.undistort_pixels(uv)
    K = cam.K
    ur = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
    vr = K[1, 1] * xy[:, 1] + K[1, 2]
    if not (np.all(np.isfinite(ur)) and np.all(np.isfinite(vr))):
        return 25 * W * H  # the largest canvas the scenario's check allows
    mx = max(0.0, -float(ur.min()), float(ur.max()) - (W - 1)) + 2
    my = max(0.0, -float(vr.min()), float(vr.max()) - (H - 1)) + 2
    return int((W + 2 * mx) * (H + 2 * my))


def estimate_run(scenario: Scenario, frames_png: bool = False, preview: bool = False) -> Estimate:
    """The :class:`Estimate` of rendering ``scenario`` (see the module docstring for the model)."""
    n = scenario.n_frames
    px = scenario.width * scenario.height
    rpx = _render_pixels(scenario)
    nv = len(scenario.vehicles)
    samples = 0
    for v in scenario.vehicles:
        wps = v.trajectory.waypoints
        for a, b in zip(wps, wps[1:]):
            samples += max(8, math.ceil(math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) / 0.05))
    memory = 320 * _MIB + 120.0 * px + (60.0 * rpx if rpx != px else 0.0) + 1.7 * _MIB * nv + 14e3 * nv * nv + 200.0 * samples
    per_frame_disk = 0.1 * px + 3000.0 * nv + (1.5 * px if frames_png else 0.0) + (0.1 * px if preview else 0.0)
    disk = n * per_frame_disk
    time_s = 3.0 + 0.01 * nv + n * (0.01 + 60e-9 * rpx + 1.5e-3 * nv + 10e-6 * nv * nv)
    return Estimate(frames=n, pixels=px, render_pixels=rpx, vehicles=nv, path_samples=samples,
                    memory_bytes=memory, disk_bytes=disk, time_s=time_s)


def budget_from_env(environ: Mapping[str, str] | None = None, **flags: float | None) -> Budget:
    """The :class:`Budget` from the defaults, then ``SYNTH_MAX_*`` environment
    variables, then ``flags`` (``memory_gib=…``; None = not given).  A bad value
    raises :class:`BudgetError` naming the variable or flag."""
    environ = os.environ if environ is None else environ
    values: dict[str, float] = {}
    for name, var in BUDGET_ENV.items():
        text = environ.get(var)
        where = var
        value = None
        if flags.get(name) is not None:
            value, where = flags[name], BUDGET_FLAGS[name]
        elif text is not None:
            try:
                value = float(text)
            except ValueError:
                raise BudgetError("<environment>", var, "a finite number > 0", Verbatim(repr(text[:60]))) from None
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise BudgetError("<command line>" if where.startswith("--") else "<environment>", where,
                              "a finite number > 0", value)
        values[name] = float(value)
    return Budget(**values)


def check_budget(scenario: Scenario, budget: Budget = Budget(), frames_png: bool = False,
                 preview: bool = False) -> Estimate:
    """The estimate of rendering ``scenario``; raises :class:`BudgetError` when
    it passes ``budget`` (naming the figure, the limit, and the flag and
    environment variable that raise it)."""
    est = estimate_run(scenario, frames_png, preview)
    for name, value, limit, unit in (
            ("memory_gib", est.memory_bytes / _GIB, budget.memory_gib, "GiB of memory"),
            ("disk_gib", est.disk_bytes / _GIB, budget.disk_gib, "GiB of disk"),
            ("time_h", est.time_s / 3600.0, budget.time_h, "h of rendering")):
        if value > limit:
            need = float(f"{value * 1.2:.2g}")
            raise BudgetError(scenario.source, "budget", f"a render within {limit:g} {unit}",
                              Verbatim(f"{est.describe()}; make it smaller "
                                    f"(--resolution, --duration, fewer vehicles) or raise the limit with "
                                    f"{BUDGET_FLAGS[name]} {need:g} (or {BUDGET_ENV[name]}={need:g})"))
    return est
