"""The re-identification decision rule, table-driven, and Table I's scoring."""
import numpy as np
import pytest

from synth.plates import plate_texture
from synth.vehicle import preset
from tracker.plates.localise import PlateCanvas
from tracker.plates.reid import ReidMatcher, ReidParams, Signature
from tracker.plates.similarity import s_shape
from tracker.plates.table import SimilarityTable

import cv2

CANVAS = PlateCanvas()


def _canvas(text, style="eu", noise=0.0, seed=0):
    tex = cv2.cvtColor(plate_texture(text, style), cv2.COLOR_RGB2GRAY).astype(np.float64) / 255.0
    plate = cv2.resize(tex, (CANVAS.width_px, CANVAS.height_px), interpolation=cv2.INTER_AREA)
    out = np.pad(plate, CANVAS.margin_px, constant_values=0.2)
    return out + np.random.default_rng(seed).normal(0, noise, out.shape)


SHAPE = preset("sedan").as_array()
RED = np.array([0.8, 0.1, 0.1])


def _sig(tid, t, x, plate=None, px=0.0, shape=SHAPE, colour=RED, frame=None):
    return Signature(tid, int(t * 30) if frame is None else frame, t, shape, np.array([x, 0.0]),
                     np.array([10.0, 0.0]), colour, plate, px, 3.0 if plate is not None else 0.0)


# (case, stored plate px, candidate text, candidate plate px, candidate x at t=2, candidate colour) → outcome
CASES = [
    ("same plate, large: the plate accepts", 120, "AB-1234", 120, 20.0, RED, "accept"),
    ("other plate of the same layout, large: the plate refuses although shape, colour, motion fit", 120, "KR-5097", 120, 20.0, RED, None),
    ("small plates, everything else fits: shape, colour, motion accept", 30, "AB-7734", 30, 20.0, RED, "accept"),
    ("small plates, far from the prediction: refused", 30, "AB-1234", 30, 60.0, RED, None),
    ("small plates, another colour: refused", 30, "AB-1234", 30, 20.0, np.array([0.1, 0.1, 0.8]), None),
    ("stored plate readable, candidate's still small: wait for it", 120, "AB-1234", 45, 20.0, RED, "defer"),
]


def _with_layout(params):
    """A matcher that has seen other vehicles' plates of the same layout (buses: never this car)."""
    m = ReidMatcher(params)
    for k, text in enumerate(["KM-5821", "TX-3069", "PL-4417", "RD-9052"]):
        m.lost(_sig(100 + k, 0.0, -50.0 * (k + 1), _canvas(text), 120, shape=preset("bus").as_array()))
    return m


@pytest.mark.parametrize("case,px_s,text,px_c,x_c,colour,outcome", CASES, ids=[c[0] for c in CASES])
def test_decision_rule(case, px_s, text, px_c, x_c, colour, outcome):
    m = _with_layout(ReidParams())
    m.lost(_sig(1, 0.0, 0.0, _canvas("AB-1234"), px_s))
    d = m.match(_sig(7, 2.0, x_c, _canvas(text, noise=0.02, seed=1), px_c, colour=colour))
    assert d.outcome == (outcome or "reject"), d.evidence[1]
    if outcome == "accept":
        assert d.track_id == 1 and d.candidate_id == 7 and 1 not in m.stored_ids
        rec = d.to_json_dict()
        assert rec["id"] == 1 and rec["evidence"]["1"]["outcome"] == "accept"


def test_a_deferred_candidate_is_decided_once_it_has_waited_long_enough():
    m = ReidMatcher(ReidParams(min_layout_plates=99, max_defer_s=1.0))
    m.lost(_sig(1, 0.0, 0.0, _canvas("AB-1234"), 120))
    assert m.match(_sig(7, 2.0, 20.0, _canvas("AB-1234", noise=0.02), 45)).outcome == "defer"
    d = m.match(_sig(7, 3.1, 31.0, _canvas("AB-1234", noise=0.02), 45))
    assert d is not None and d.outcome == "accept"


def test_another_shape_is_gated_and_old_signatures_time_out():
    m = ReidMatcher(ReidParams(timeout_s=5.0))
    m.lost(_sig(1, 0.0, 0.0))
    d = m.match(_sig(7, 1.0, 10.0, shape=preset("bus").as_array()))
    assert d.outcome == "reject" and d.evidence[1]["outcome"] == "gated"
    assert m.match(_sig(8, 6.0, 60.0)) is None and m.stored_ids == ()


def test_shape_similarity_formula():
    assert s_shape(SHAPE, SHAPE) == 1.0
    # every parameter 2.45 σ off: exp(−½ 2.45²) ≈ 0.05 = the paper's τ_shape
    from tracker.plates.similarity import ShapeTolerance
    sig = ShapeTolerance().sigmas()
    assert s_shape(SHAPE, SHAPE + 2.4477 * sig) == pytest.approx(0.05, abs=1e-3)


def test_table_scores_rank1_and_margins():
    M = np.array([[0.9, 0.5, 0.2], [0.3, 0.6, 0.7], [0.1, 0.2, 0.8]])
    t = SimilarityTable("lss", ("01", "02", "03"), M)
    np.testing.assert_allclose(t.margins, [0.4, -0.1, 0.6])
    assert t.rank1 == pytest.approx(2 / 3)
    assert t.to_json_dict()["worst_margin"] == pytest.approx(-0.1)
