"""Trajectories: a smooth path through waypoints and a speed profile along it.

Pure numpy.  The path is a centripetal Catmull-Rom spline through the
waypoints (C1, so the yaw taken from its tangent is continuous; the
centripetal knots keep it free of cusps and loops, and collinear waypoints
give a straight, monotone path), parameterised by arc length through dense
sampling.  The speed along the path follows a limit profile (cruise speed,
speed changes at waypoints, stops) within a bound on the acceleration; time
is then integrated exactly, with constant acceleration between samples.

Units: metres, seconds, radians; yaw counter-clockwise from the world x axis.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["MotionError", "PathMotion", "DEFAULT_SAMPLE_STEP_M"]

#: Spacing of the dense path samples (metres).
DEFAULT_SAMPLE_STEP_M = 0.05
#: Consecutive waypoints closer than this are rejected (metres).
MIN_WAYPOINT_GAP_M = 0.05


class MotionError(ValueError):
    """A trajectory cannot be built (too few or coincident waypoints, bad speeds)."""


def _wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap to (−π, π]."""
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


class PathMotion:
    """A vehicle's motion along a smooth path through waypoints.

    Parameters
    ----------
    waypoints_xy : (N, 2) world metres, N ≥ 2, consecutive points distinct
    speed_mps : cruise speed until a waypoint sets another one
    start_s : time the vehicle enters the world at the first waypoint
    accel_mps2 : bound on |dv/dt| along the path
    waypoint_speeds_mps : (N,) optional; a finite value at waypoint i is the
        cruise speed from waypoint i on (the vehicle slows down before it to
        pass it at that speed, or speeds up after it); NaN keeps the current one
    stop_s : (N,) optional dwell times; ``> 0`` stops the vehicle at that
        waypoint (speed 0 there) for that long
    sample_step_m : spacing of the dense arc-length samples

    The vehicle enters at the first waypoint at its cruise speed (at rest if
    the first waypoint is a stop) and leaves the world when it reaches the last
    one (after that waypoint's dwell, if any).
    """

    def __init__(self, waypoints_xy: np.ndarray, *, speed_mps: float, start_s: float = 0.0,
                 accel_mps2: float = 2.0, waypoint_speeds_mps: Sequence[float] | None = None,
                 stop_s: Sequence[float] | None = None, sample_step_m: float = DEFAULT_SAMPLE_STEP_M):
        P = np.asarray(waypoints_xy, dtype=np.float64)
        if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 2:
            raise MotionError(f"waypoints: expected an (N ≥ 2, 2) array, found shape {P.shape}")
        if not np.all(np.isfinite(P)):
            raise MotionError("waypoints: expected finite coordinates")
        gaps = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.any(gaps < MIN_WAYPOINT_GAP_M):
            i = int(np.argmin(gaps))
            raise MotionError(f"waypoints {i} and {i + 1}: expected points at least {MIN_WAYPOINT_GAP_M} m apart, "
                              f"found {gaps[i]:.3g} m")
        n = P.shape[0]
        v_wp = np.full(n, np.nan) if waypoint_speeds_mps is None else np.array(
            [np.nan if v is None else float(v) for v in waypoint_speeds_mps])
        dwell = np.zeros(n) if stop_s is None else np.asarray(stop_s, dtype=np.float64)
        if v_wp.shape != (n,) or dwell.shape != (n,):
            raise MotionError(f"waypoint speeds / stops: expected {n} values each")
        for name, value in (("speed_mps", speed_mps), ("accel_mps2", accel_mps2), ("sample_step_m", sample_step_m)):
            if not (math.isfinite(value) and value > 0):
                raise MotionError(f"{name}: expected a finite number > 0, found {value!r}")
        if not math.isfinite(start_s):
            raise MotionError(f"start_s: expected a finite number, found {start_s!r}")
        if np.any(v_wp[np.isfinite(v_wp)] <= 0) or np.any(np.isinf(v_wp)):
            raise MotionError("waypoint speeds: expected finite numbers > 0 (use stop_s to stop)")
        if np.any(~np.isfinite(dwell)) or np.any(dwell < 0):
            raise MotionError("stop_s: expected finite numbers ≥ 0")

        self.waypoints_xy = P
        self.speed_mps = float(speed_mps)
        self.start_s = float(start_s)
        self.accel_mps2 = float(accel_mps2)
        self._build_path(P, sample_step_m)
        self._build_speed_profile(v_wp, dwell)

    @classmethod
    def from_trajectory(cls, trajectory, sample_step_m: float = DEFAULT_SAMPLE_STEP_M) -> "PathMotion":
        """Build from a :class:`synth.scenario.Trajectory`."""
        wps = trajectory.waypoints
        return cls(np.array([[w.x_m, w.y_m] for w in wps]), speed_mps=trajectory.speed_mps,
                   start_s=trajectory.start_s, accel_mps2=trajectory.accel_mps2,
                   waypoint_speeds_mps=[w.speed_mps for w in wps], stop_s=[w.stop_s for w in wps],
                   sample_step_m=sample_step_m)

    # -- the path -------------------------------------------------------------
    def _build_path(self, P: np.ndarray, step: float) -> None:
        n = P.shape[0]
        # Phantom end points by reflection: P₋₁ = 2P₀ − P₁, P_N = 2P_{N−1} − P_{N−2}
        E = np.vstack([2 * P[0] - P[1], P, 2 * P[-1] - P[-2]])
        # Centripetal knot spacing: Δt_i = ‖P_{i+1} − P_i‖^½
        dt = np.linalg.norm(np.diff(E, axis=0), axis=1) ** 0.5
        p0, p1, p2, p3 = E[:-3], E[1:-2], E[2:-1], E[3:]
        d0, d1, d2 = dt[:-2, None], dt[1:-1, None], dt[2:, None]
        # Tangents of the non-uniform Catmull-Rom segment [t1, t2] (per unit knot):
        # m1 = (p1 − p0)/Δt0 − (p2 − p0)/(Δt0 + Δt1) + (p2 − p1)/Δt1
        # m2 = (p2 − p1)/Δt1 − (p3 − p1)/(Δt1 + Δt2) + (p3 − p2)/Δt2
        m1 = (p1 - p0) / d0 - (p2 - p0) / (d0 + d1) + (p2 - p1) / d1
        m2 = (p2 - p1) / d1 - (p3 - p1) / (d1 + d2) + (p3 - p2) / d2
        # Hermite tangents on u ∈ [0, 1]: M = Δt1 · m
        M1, M2 = m1 * d1, m2 * d1
        chord = np.linalg.norm(p2 - p1, axis=1)
        counts = np.maximum(8, np.ceil(chord / step).astype(int))
        seg = np.repeat(np.arange(n - 1), counts)
        u = np.concatenate([np.arange(c) / c for c in counts])
        seg = np.append(seg, n - 2)
        u = np.append(u, 1.0)[:, None]
        u2, u3 = u * u, u * u * u
        # p(u) = (2u³ − 3u² + 1) p1 + (u³ − 2u² + u) M1 + (−2u³ + 3u²) p2 + (u³ − u²) M2
        xy = ((2 * u3 - 3 * u2 + 1) * p1[seg] + (u3 - 2 * u2 + u) * M1[seg]
              + (-2 * u3 + 3 * u2) * p2[seg] + (u3 - u2) * M2[seg])
        # p′(u) = (6u² − 6u) p1 + (3u² − 4u + 1) M1 + (−6u² + 6u) p2 + (3u² − 2u) M2
        dxy = ((6 * u2 - 6 * u) * p1[seg] + (3 * u2 - 4 * u + 1) * M1[seg]
               + (-6 * u2 + 6 * u) * p2[seg] + (3 * u2 - 2 * u) * M2[seg])
        # s_k = Σ_{j<k} ‖p_{j+1} − p_j‖ (chord approximation of arc length)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
        # ψ = atan2(y′, x′), unwrapped so that interpolation never jumps by 2π
        yaw = np.unwrap(np.arctan2(dxy[:, 1], dxy[:, 0]))
        self._s, self._xy, self._yaw = s, xy, yaw
        self._seg = seg
        # waypoint i sits at the first sample of segment i (the last at the end)
        self.waypoint_s = np.append(s[np.concatenate([[0], np.cumsum(counts)[:-1]])], s[-1])
        self._wp_index = np.append(np.concatenate([[0], np.cumsum(counts)[:-1]]), len(s) - 1)

    @property
    def length_m(self) -> float:
        """Arc length of the path (metres)."""
        return float(self._s[-1])

    def path_at(self, s_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position and heading at arc length ``s_m`` (clipped to the path): x, y, yaw."""
        s = np.clip(np.asarray(s_m, dtype=np.float64), 0.0, self._s[-1])
        x = np.interp(s, self._s, self._xy[:, 0])
        y = np.interp(s, self._s, self._xy[:, 1])
        yaw = _wrap_angle(np.interp(s, self._s, self._yaw))
        return x, y, yaw

    # -- the speed profile ----------------------------------------------------
    def _build_speed_profile(self, v_wp: np.ndarray, dwell: np.ndarray) -> None:
        n = len(v_wp)
        # Cruise limit of segment i: c_i = v_i where waypoint i sets a speed, else c_{i−1}
        c = np.empty(n)
        current = self.speed_mps
        for i in range(n):
            if np.isfinite(v_wp[i]):
                current = v_wp[i]
            c[i] = current
        vlim = c[self._seg]
        # At waypoint i the limit is min(c_{i−1}, c_i): a lower speed is reached by the waypoint
        idx = self._wp_index
        vlim[idx[1:]] = np.minimum(c[:-1], c[1:])
        vlim[idx[0]] = c[0]
        stops = dwell > 0
        vlim[idx[stops]] = 0.0
        s, a = self._s, self.accel_mps2
        # Forward (acceleration) bound: v_k² ≤ min_{j≤k} (v̄_j² + 2a (s_k − s_j))
        #   = 2a s_k + cummin_{j≤k}(v̄_j² − 2a s_j)
        fwd = 2 * a * s + np.minimum.accumulate(vlim ** 2 - 2 * a * s)
        # Backward (braking) bound: v_k² ≤ min_{j≥k} (v̄_j² + 2a (s_j − s_k))
        #   = −2a s_k + cummin_{j≥k}(v̄_j² + 2a s_j)
        bwd = -2 * a * s + np.minimum.accumulate((vlim ** 2 + 2 * a * s)[::-1])[::-1]
        # v_k = √min(forward, backward): both passes in one (the bounds compose)
        v = np.sqrt(np.maximum(np.minimum(fwd, bwd), 0.0))
        v[idx[stops]] = 0.0
        # Constant acceleration between samples: Δt_k = 2 Δs_k / (v_k + v_{k+1})
        ds = np.diff(s)
        dt = 2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-12)
        wait = np.zeros_like(s)
        wait[idx[stops]] = dwell[stops]
        # arrival at sample k: t_k = t₀ + Σ_{j<k} (w_j + Δt_j); departure t_k + w_k
        arrive = self.start_s + np.concatenate([[0.0], np.cumsum(wait[:-1] + dt)])
        # Knots (t, s, v) of a piecewise constant-acceleration motion; a stop adds
        # a second knot at the same s, w later.
        rep = np.where(wait > 0, 2, 1)
        kt = np.repeat(arrive, rep)
        ks = np.repeat(s, rep)
        kv = np.repeat(v, rep)
        second = np.cumsum(rep) - 1  # index of the last knot of each sample
        kt[second] += wait  # departure time for the repeated knot (no-op where w = 0)
        self._kt, self._ks, self._kv = kt, ks, kv
        self.profile_s, self.profile_speed_mps = s, v

    @property
    def end_s(self) -> float:
        """Time the vehicle reaches the last waypoint (and leaves the world)."""
        return float(self._kt[-1])

    def states_at(self, t_s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The motion at many times at once.

        Parameters
        ----------
        t_s : (T,) seconds

        Returns
        -------
        state : (T, 4) float64 ``x_m, y_m, yaw_rad, speed_mps``; NaN where absent
        present : (T,) bool, ``start_s ≤ t ≤ end_s``
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        present = (t >= self._kt[0]) & (t <= self._kt[-1])
        tc = np.clip(t, self._kt[0], self._kt[-1])
        k = np.clip(np.searchsorted(self._kt, tc, side="right") - 1, 0, len(self._kt) - 2)
        ta, sa, va, vb = self._kt[k], self._ks[k], self._kv[k], self._kv[k + 1]
        span = self._kt[k + 1] - ta
        # a = (v_b − v_a) / (t_b − t_a);  τ = t − t_a
        acc = np.where(span > 0, (vb - va) / np.where(span > 0, span, 1.0), 0.0)
        tau = tc - ta
        # s = s_a + v_a τ + ½ a τ²;  v = v_a + a τ
        s = np.minimum(sa + va * tau + 0.5 * acc * tau * tau, self._ks[k + 1])
        speed = np.maximum(va + acc * tau, 0.0)
        x, y, yaw = self.path_at(s)
        state = np.stack([x, y, yaw, speed], axis=-1)
        state[~present] = np.nan
        return state, present

    def state_at(self, t_s: float) -> tuple[float, float, float, float] | None:
        """``(x_m, y_m, yaw_rad, speed_mps)`` at time ``t_s``, or None before
        ``start_s`` and after ``end_s`` (the vehicle is not in the world)."""
        state, present = self.states_at(float(t_s))
        if not present[0]:
            return None
        x, y, yaw, v = state[0]
        return float(x), float(y), float(yaw), float(v)
