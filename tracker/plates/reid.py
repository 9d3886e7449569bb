"""Re-identification after total occlusion (Lee 2013 §3.3), with evidence fusion.

A tracker (kcmk3d) calls :meth:`ReidMatcher.lost` with a :class:`Signature`
when a track is lost to total occlusion, and :meth:`ReidMatcher.match` with a
candidate's signature for every new vehicle (each frame until it is decided).

Evidence for a stored signature S and a candidate C, Δt = t_C − t_S:

* s_shape (similarity.s_shape) of the 12 parameters — a gate: s_shape ≥ τ_shape;
* s_ssd of the plates (similarity.s_ssd: ECC alignment, layout μ = the mean
  field of the plates of every *other* vehicle the matcher has seen, once there
  are ``min_layout_plates`` of them; with fewer, raw LSS: a mean of two or three
  plates that include the compared ones distorts more than it removes);
* s_colour = exp(−½ (‖rgb_C − rgb_S‖ / σ_colour)²), mean body colours in [0, 1];
* s_motion = exp(−½ (‖x_C − (x_S + v_S Δt)‖ / σ_m)²), σ_m = σ₀ + σ_v Δt
  (the constant-velocity prediction, its uncertainty growing with the time lost).

Plate weight w = w_size · w_sharp, w_size = clip((L − L₀) / (L₁ − L₀), 0, 1) with L
the smaller of the two plates' long edges (L₀ = 40 px: nothing reads a smaller
plate; L₁ = 90 px), w_sharp = clip(sharpness / sharp_ref, 0, 1) of the blurrier.

Decision per stored signature, in order:
1. Δt > timeout, or s_shape < τ_shape → not this one;
2. w = 1 (both plates large and sharp): the plate decides: accept iff s_ssd ≥ τ_ssd;
3. w < w_decide while the stored plate alone would weigh ≥ w_decide, the
   candidate has been waiting less than ``max_defer_s`` and the evidence besides
   the plate, (s_shape s_colour s_motion)^(1/3), would accept (≥ τ_fused):
   ``defer`` (call again with a later view: its plate may come into view or grow;
   a vehicle that shape, colour or motion already exclude is not kept waiting);
4. else fuse: F = w · [s_ssd ≥ τ_ssd] + (1 − w) · (s_shape s_colour s_motion)^(1/3)
   (the geometric mean of the known terms: s_colour is left out where a
   colour is unknown); accept iff F ≥ τ_fused.
Among accepted signatures the largest F wins (F = 1 for a plate decision);
an accepted signature leaves the store.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .selfsim import SelfSimField
from .similarity import (LayoutModel, PlateMatchParams, ShapeTolerance, align_plate, match_resolution, plate_field,
                         s_shape, s_ssd)

__all__ = ["ReidParams", "Signature", "ReidDecision", "ReidMatcher", "plate_weight"]


@dataclass(frozen=True)
class ReidParams:
    """Thresholds of the re-identification (docs/plates.md says how each was chosen)."""

    tau_shape: float = 0.05
    tau_ssd: float = 0.75
    tau_fused: float = 0.6
    w_decide: float = 0.5
    timeout_s: float = 10.0
    max_defer_s: float = 3.0
    min_plate_px: float = 40.0
    full_plate_px: float = 90.0
    sharp_ref: float = 1.5
    sigma_colour: float = 0.15
    sigma_motion0_m: float = 1.5
    sigma_motion_v_mps: float = 1.0
    min_layout_plates: int = 5
    shape_tolerance: ShapeTolerance = field(default_factory=ShapeTolerance)
    plate: PlateMatchParams = field(default_factory=PlateMatchParams)

    def __post_init__(self) -> None:
        for name in ("tau_shape", "tau_fused", "w_decide"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name}: expected in [0, 1], found {getattr(self, name)!r}")
        if not -1 <= self.tau_ssd <= 1:
            raise ValueError(f"tau_ssd: expected in [-1, 1], found {self.tau_ssd!r}")
        if not 0 < self.min_plate_px < self.full_plate_px:
            raise ValueError(f"min_plate_px, full_plate_px: expected 0 < min < full, found "
                             f"{self.min_plate_px!r}, {self.full_plate_px!r}")
        for name in ("timeout_s", "max_defer_s", "sharp_ref", "sigma_colour", "sigma_motion0_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected > 0, found {getattr(self, name)!r}")
        if self.sigma_motion_v_mps < 0:
            raise ValueError(f"sigma_motion_v_mps: expected ≥ 0, found {self.sigma_motion_v_mps!r}")


@dataclass(frozen=True, eq=False)
class Signature:
    """What is known of a vehicle at one moment.

    track_id : the tracker's id; frame, time_s : when
    shape : (12,) metres, the order of synth.vehicle.SHAPE_PARAMETERS
    plate : view-normalised plate canvas (rows, cols float grey), or None
    plate_length_px : its long edge in the frame; plate_sharpness : localise.plate_sharpness
    colour_rgb : (3,) body colour in [0, 1], or None where no unoccluded view gave one
    position_xy_m, velocity_mps : (2,) world ground plane
    """

    track_id: int
    frame: int
    time_s: float
    shape: np.ndarray
    position_xy_m: np.ndarray
    velocity_mps: np.ndarray
    colour_rgb: np.ndarray | None
    plate: np.ndarray | None = None
    plate_length_px: float = 0.0
    plate_sharpness: float = 0.0


@dataclass(frozen=True)
class ReidDecision:
    """``outcome`` "accept" (``track_id`` comes back for ``candidate_id``), "defer"
    (ask again with a later view) or "reject" (a new vehicle); ``evidence`` per
    compared stored id."""

    outcome: str
    candidate_id: int
    frame: int
    track_id: int | None
    lost_frame: int | None
    evidence: dict[int, dict[str, Any]]

    def to_json_dict(self) -> dict[str, Any]:
        """The ``reid`` record of tracks.jsonl (docs/tracks-format.md)."""
        return {"outcome": self.outcome, "id": self.track_id, "candidate": self.candidate_id, "frame": self.frame,
                "lost_frame": self.lost_frame, "evidence": {str(k): v for k, v in self.evidence.items()}}


def plate_weight(a: Signature, b: Signature, params: ReidParams) -> float:
    """w = w_size · w_sharp of the weaker of two plates (0 when either has none)."""
    if a.plate is None or b.plate is None:
        return 0.0
    L = min(a.plate_length_px, b.plate_length_px)
    # w_size = clip((L − L₀) / (L₁ − L₀), 0, 1)
    w_size = np.clip((L - params.min_plate_px) / (params.full_plate_px - params.min_plate_px), 0.0, 1.0)
    # w_sharp = clip(sharpness / sharp_ref, 0, 1)
    w_sharp = np.clip(min(a.plate_sharpness, b.plate_sharpness) / params.sharp_ref, 0.0, 1.0)
    return float(w_size * w_sharp)


class ReidMatcher:
    """The store of lost tracks' signatures and the decision rule (module docstring)."""

    def __init__(self, params: ReidParams = ReidParams()):
        self.params = params
        self._stored: dict[int, Signature] = {}
        self._fields: dict[int, SelfSimField] = {}
        self._layout_fields: dict[int, SelfSimField] = {}  # one plate per track id
        self._first_seen: dict[int, float] = {}

    @property
    def stored_ids(self) -> tuple[int, ...]:
        return tuple(self._stored)

    def _remember_plate(self, sig: Signature) -> None:
        if sig.plate is not None and sig.plate_length_px >= self.params.min_plate_px:
            self._layout_fields.setdefault(sig.track_id, plate_field(sig.plate, self.params.plate))

    def lost(self, sig: Signature) -> None:
        """Store the signature of a track lost to total occlusion (replaces an older one of that id)."""
        self._stored[sig.track_id] = sig
        if sig.plate is not None:
            self._fields[sig.track_id] = plate_field(sig.plate, self.params.plate)
        self._remember_plate(sig)

    def forget(self, track_id: int) -> bool:
        """Drop a stored signature (its track was found again by the tracker itself); True if one was stored."""
        self._fields.pop(track_id, None)
        return self._stored.pop(track_id, None) is not None

    def expire(self, time_s: float) -> list[int]:
        """Forget signatures lost longer than the time-out; returns their ids."""
        old = [k for k, s in self._stored.items() if time_s - s.time_s > self.params.timeout_s]
        for k in old:
            self._stored.pop(k)
            self._fields.pop(k, None)
        return old

    def _layout(self, *leave_out: int) -> LayoutModel | None:
        """μ of the plates of every other vehicle seen (the compared two left out), or None if too few."""
        fields = [f for k, f in self._layout_fields.items() if k not in leave_out]
        if len(fields) < self.params.min_layout_plates:
            return None
        return LayoutModel.from_fields(fields)

    def _evidence(self, s: Signature, c: Signature, layout: LayoutModel | None) -> dict[str, Any]:
        p = self.params
        dt = c.time_s - s.time_s
        ev: dict[str, Any] = {"lost_frame": s.frame, "dt_s": round(dt, 3)}
        ev["s_shape"] = s_shape(s.shape, c.shape, p.shape_tolerance)
        # s_colour = exp(−½ (‖Δrgb‖ / σ_colour)²); None where either colour is unknown
        ev["s_colour"] = None if s.colour_rgb is None or c.colour_rgb is None else float(
            np.exp(-0.5 * (np.linalg.norm(c.colour_rgb - s.colour_rgb) / p.sigma_colour) ** 2))
        # x̂ = x_S + v_S Δt;  σ_m = σ₀ + σ_v Δt;  s_motion = exp(−½ (‖x_C − x̂‖ / σ_m)²)
        err = float(np.linalg.norm(c.position_xy_m - (s.position_xy_m + s.velocity_mps * dt)))
        sigma = p.sigma_motion0_m + p.sigma_motion_v_mps * max(dt, 0.0)
        ev["motion_error_m"] = round(err, 3)
        ev["s_motion"] = float(np.exp(-0.5 * (err / sigma) ** 2))
        ev["plate_weight"] = w = plate_weight(s, c, p)
        ev["plate_px"] = [round(s.plate_length_px, 1), round(c.plate_length_px, 1)]
        ev["s_ssd"] = None
        if w > 0 and s.track_id in self._fields:
            a, b = match_resolution(s.plate, s.plate_length_px, c.plate, c.plate_length_px, p.plate)
            fa = self._fields[s.track_id] if a is s.plate else plate_field(a, p.plate)
            ev["s_ssd"] = s_ssd(fa, plate_field(align_plate(a, b, p.plate), p.plate), layout)
        return ev

    def _decide(self, s: Signature, c: Signature, ev: dict[str, Any]) -> tuple[str, float]:
        """(outcome, F): outcome "accept", "reject", "defer" or "gated" (module docstring steps 1–4)."""
        p = self.params
        if ev["dt_s"] > p.timeout_s or ev["s_shape"] < p.tau_shape:
            return "gated", 0.0
        w, ssd = ev["plate_weight"], ev["s_ssd"]
        plate_ok = ssd is not None and ssd >= p.tau_ssd
        if w >= 1.0:
            return ("accept", 1.0) if plate_ok else ("reject", 0.0)
        # the evidence besides the plate: (s_shape · s_colour · s_motion)^(1/3) (known terms only)
        terms = [v for v in (ev["s_shape"], ev["s_colour"], ev["s_motion"]) if v is not None]
        other = float(np.prod(terms)) ** (1.0 / len(terms))
        waited = c.time_s - self._first_seen.get(c.track_id, c.time_s)
        if (w < p.w_decide and plate_weight(s, s, p) >= p.w_decide and waited < p.max_defer_s
                and other >= p.tau_fused):  # only where the rest would accept: then the plate must decide
            return "defer", 0.0
        # F = w · [s_ssd ≥ τ_ssd] + (1 − w) · other
        F = w * float(plate_ok) + (1.0 - w) * other
        return ("accept" if F >= p.tau_fused else "reject"), float(F)

    def match(self, cand: Signature) -> ReidDecision | None:
        """Compare a new vehicle with every stored signature.

        Returns an "accept" decision (its ``track_id`` is the id to restore; that
        signature leaves the store), a "defer" decision (no verdict yet: call again
        with a later view of the candidate), a "reject" decision (no stored
        vehicle is it: a new id; the evidence says why), or None when nothing is
        stored.
        """
        self._first_seen.setdefault(cand.track_id, cand.time_s)
        self.expire(cand.time_s)
        if not self._stored:
            return None
        evidence, best, deferred = {}, None, False
        for tid, s in self._stored.items():
            ev = self._evidence(s, cand, self._layout(tid, cand.track_id))
            outcome, F = self._decide(s, cand, ev)
            ev.update(outcome=outcome, fused=round(F, 4))
            evidence[tid] = ev
            deferred |= outcome == "defer"
            if outcome == "accept" and (best is None or F > best[1]):
                best = (tid, F)
        if best is not None:
            s = self._stored.pop(best[0])
            self._fields.pop(best[0], None)
            self._remember_plate(cand)
            return ReidDecision("accept", cand.track_id, cand.frame, best[0], s.frame, evidence)
        if deferred:
            return ReidDecision("defer", cand.track_id, cand.frame, None, None, evidence)
        self._remember_plate(cand)
        return ReidDecision("reject", cand.track_id, cand.frame, None, None, evidence)
