"""The parameters of ``features`` (Roberts 2008 §3: "window size 5×5 … 7×7 for SSD … a
boundary … thresholds for feature selection and tracking … based on the size of vehicles"),
with the grouping's and the boxes' (docs/features.md)."""
from __future__ import annotations

from dataclasses import dataclass, field

from ...association import LifeCycleParams
from ...registration import RegistrationParams

__all__ = ["FeaturesParams"]


@dataclass(frozen=True)
class FeaturesParams:
    """Parameters of ``features`` (Roberts 2008 §3: the user's choices, set from vehicle size).

    Attributes
    ----------
    registration : frame-to-frame registration (:class:`tracker.registration.RegistrationParams`)
    life : confirmation (``n_init`` frames with points) and coasting (``max_age``) of a vehicle
    harris_window_px, harris_k : the 5×5 window and k of eq. 1
    tau_c : Harris quality threshold (intensities in [0, 1])
    spacing_px : minimum distance between feature points
    margin_px : the boundary left out of consideration
    ssd_window_px : the SSD window (7×7)
    search_first_px, search_px : search-area radius without motion history (the second frame)
        and with it (centred on the constant-velocity prediction)
    tau_ssd : the largest best SSD of a kept point (grey levels², summed over the window)
    tau_d, tau_d_moving : grey-level change of three-frame change detection (a still camera; a
        moving one, whose registered frames differ more)
    change_rule : ``"or"`` (either difference: flat-shaded vehicles) or ``"and"`` (both: the
        classic rule, for textured ones); :mod:`.change` says why
    change_colour : when the camera moves, compare colour frames (a pixel changes where any channel does), not grey:
        aerial_turning's red sedan is 65 grey levels on a road of 78 (below ``tau_d_moving``) but
        differs in its red channel, so in grey only its dark windows changed (a box ~12×14 px of its 12×26)
    blur_px : σ of the Gaussian smoothing of the frames change detection compares when the camera
        moves (pixels; 0: none): a moving camera's sub-pixel shifts re-alias thin lines (lane marks), which no
        registration undoes; measured on aerial_turning, frame 41, |ΔI| > 15 after registration
        on 4.3 % of the pixels unsmoothed, 0.5 % with σ = 1
    vehicle_size_m : the expected vehicle size (length, metres of road)
    close_fraction_moving : the closing on a moving camera's colour change masks, where more of a
        flat-shaded car changes than in grey: smaller than the gap between cars in
        adjacent lanes (3.5 m − 1.8 m, less the smoothing), which 0.35 · L = 1.6 m bridged
        (aerial_passing's two eastbound cars were one region)
    open_fraction, close_fraction : the morphology's opening and closing elements, as fractions
        of ``vehicle_size_m``
    split_area_fraction : a vehicle whose regions together cover more than this · vehicle_size_m² of
        road holds two (born over two cars side by side): it keeps the region with most of its points;
        a region this large is no vehicle's box (it is only pushed inside it); 0: off
    join_gap_fraction : an unowned region within this · vehicle_size_m of a vehicle's own joins them
        (a flat body's two end pieces) while together they cover ≤ split_area_fraction · L²; 0: off
    point_pad_fraction : a box reaches at most this · vehicle_size_m past its vehicle's points; 0: off
    min_area_fraction : smallest region, as a fraction of vehicle_size_m² of road
    reselect_every : frames between feature reselections (0: only on the first frame with a mask)
    births_every : frames between searches of the regions no vehicle owns for new (or re-acquired)
        vehicles, between reselections too (0: only at reselections): a vehicle entering at 11 m/s
        crosses 16 px of a 320×240 aerial view in the 5 frames between reselections
    refill : at a reselection, vehicles recover the points they lost (false: points are selected
        once per vehicle, at its birth or re-acquisition — the paper's turning and passing runs)
    max_points : points selected per vehicle (and recovered up to)
    min_points : points a vehicle needs in a region to own it, and to be hit
    own_fraction : … or this fraction of its points on the mask, whichever is larger
    outlier_px : a point moving more than this (or half its vehicle's motion) unlike its vehicle is dropped
    reacquire_iou : IoU of a coasting vehicle's predicted box with a new region to re-acquire it
    output_coast : a confirmed vehicle without points is reported for up to this many frames
    off_mask_s : a point off the change mask this long is dropped (it has slid onto the
        background while the rest of its vehicle is seen moving)
    stopped_hold_s : a vehicle with every point off the change mask has stopped (a stopped vehicle
        shows no change): its points go on by SSD alone, for up to this long
    min_region_fraction, shrink_rate : a vehicle's region narrower or lower than this fraction of
        its box does not set the box (it is moved by its points); a smaller region shrinks the
        box by this fraction of the difference a frame
    max_accel_px : a point whose own motion changes by more than this (or half its speed) in a
        frame has jumped onto another surface (a passing vehicle) and is dropped; 1.5 px (was 0.75):
        on passing at its own 640×480 the approaching pickup's points accelerate in the image by
        more than 0.75 px a frame and were dropped before the pass (at 320×240 and on turning,
        aerial_turning, aerial_sign and aerial_passing 1.5 changes nothing or helps)
    min_confirm_motion_px : a vehicle is confirmed only once its box centre has moved this far
        from where it was born (points on a static corner inside a region never move)
    slow_stride : frames k of the slow movers' change (:mod:`.slow`: the change of I_{t−1} against
        I_{t−1−k}, added where the one-frame change covers less than ``slow_max_overlap`` of it;
        the paper's dark, slow vehicles, §3.1); 0: off
    slow_max_overlap : see ``slow_stride``
    """

    registration: RegistrationParams = field(default_factory=RegistrationParams)
    life: LifeCycleParams = field(default_factory=lambda: LifeCycleParams(n_init=3, max_age=10))
    harris_window_px: int = 5
    harris_k: float = 0.04
    tau_c: float = 1e-5
    spacing_px: int = 3
    margin_px: int = 6
    ssd_window_px: int = 7
    search_first_px: int = 10
    search_px: int = 3
    tau_ssd: float = 40000.0  # ≈ 49 · 28.6²: an RMS difference of 28.6 grey levels over the 7×7 window
    tau_d: float = 8.0
    change_rule: str = "or"
    change_colour: bool = True
    split_area_fraction: float = 2.0
    join_gap_fraction: float = 0.35
    point_pad_fraction: float = 0.5
    blur_px: float = 1.0
    tau_d_moving: float = 15.0
    vehicle_size_m: float = 4.5
    open_fraction: float = 0.0
    close_fraction: float = 0.35
    close_fraction_moving: float = 0.15
    min_area_fraction: float = 0.05
    reselect_every: int = 5
    births_every: int = 1
    refill: bool = True
    max_points: int = 30
    min_points: int = 2
    own_fraction: float = 0.2
    outlier_px: float = 1.5
    reacquire_iou: float = 0.1
    output_coast: int = 3
    off_mask_s: float = 2.0
    stopped_hold_s: float = 6.0
    min_region_fraction: float = 0.5
    shrink_rate: float = 0.5
    max_accel_px: float = 1.5
    min_confirm_motion_px: float = 3.0
    slow_stride: int = 4
    slow_max_overlap: float = 0.5

    def __post_init__(self) -> None:
        for name in ("harris_window_px", "ssd_window_px", "search_first_px", "search_px", "max_points",
                     "min_points", "spacing_px"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"features {name!r}: expected ≥ 1, found {getattr(self, name)!r}")
        for name in ("harris_window_px", "ssd_window_px"):
            if int(getattr(self, name)) % 2 == 0:
                raise ValueError(f"features {name!r}: expected an odd window, found {getattr(self, name)!r}")
        for name in ("tau_ssd", "tau_d", "vehicle_size_m", "close_fraction", "close_fraction_moving", "own_fraction",
                     "outlier_px"):
            if not float(getattr(self, name)) > 0:
                raise ValueError(f"features {name!r}: expected > 0, found {getattr(self, name)!r}")
        if self.change_rule not in ("and", "or"):
            raise ValueError(f"features 'change_rule': expected 'and' or 'or', found {self.change_rule!r}")
        for name in ("margin_px", "reselect_every", "births_every", "slow_stride"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"features {name!r}: expected ≥ 0, found {getattr(self, name)!r}")
        for name in ("split_area_fraction", "join_gap_fraction", "point_pad_fraction"):
            if not float(getattr(self, name)) >= 0:
                raise ValueError(f"features {name!r}: expected ≥ 0 (0: off), found {getattr(self, name)!r}")
