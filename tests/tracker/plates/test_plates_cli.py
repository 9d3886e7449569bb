"""`tracker plates`: errors are one line and exit 2; on plates_10 (640×480) both modes identify every plate."""
import json

import pytest

from tracker.cli import main
from tracker.plates.gtnoise import main as gtnoise_main


def test_a_missing_run_directory_is_one_error_line(tmp_path, capsys):
    assert main(["plates", str(tmp_path / "nope"), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "tracker plates: error:" in err and "nope" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


@pytest.mark.gl
@pytest.mark.slow
def test_table1_on_plates_10_identifies_every_plate_in_both_modes(plate_runs, tmp_path, capsys):
    run = plate_runs("plates_10")
    tracks = tmp_path / "gtnoise"
    assert gtnoise_main([str(run), "-o", str(tracks)]) == 0
    assert main(["plates", str(run), "-o", str(tmp_path / "t1"), "--tracks", str(tracks)]) == 0
    doc = json.loads((tmp_path / "t1" / "plates.json").read_text())
    for mode in ("ground-truth", "tracker"):
        lss = doc["modes"][mode]["methods"]["lss"]
        assert len(lss["labels"]) == 10
        assert lss["rank1"] == 1.0, (mode, lss["margins"])
        # issue 10's target; measured +0.278 / +0.282 (gtnoise) on the 640×480 render (docs/plates.md §5)
        assert lss["worst_margin"] >= 0.2, (mode, lss["margins"])
    assert (tmp_path / "t1" / "plates.md").read_text().startswith("# Table I")


@pytest.mark.parametrize("flag,value", [("--min-plate-px", "-3"), ("--gap-frames", "0")])
def test_a_bad_view_rule_names_the_flag(tmp_path, capsys, flag, value):
    assert main(["plates", str(tmp_path), "-o", str(tmp_path / "out"), flag, value]) == 2
    assert flag in capsys.readouterr().err


@pytest.mark.gl
@pytest.mark.slow
def test_the_bench_tabulates_plates_10_in_both_modes(plate_runs, tmp_path):
    """tracker bench's hook: plates/ in the report, a Table I section for index.md; tracker mode on the
    kcmk3d result's tracks (here gtnoise tracks stand in), ground-truth mode alone when there are none."""
    from types import SimpleNamespace

    from tracker.bench import _plates_table
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "plates_10").symlink_to(plate_runs("plates_10"))
    report = tmp_path / "report"
    assert gtnoise_main([str(runs / "plates_10"), "-o", str(report / "tracks" / "k")]) == 0
    bar = SimpleNamespace(set_postfix_str=lambda s: None)
    results = [{"scenario": "plates_10", "method": "kcmk3d", "detections_source": "own"}]
    md = _plates_table(runs, ["passing", "plates_10"], results, [{"tracks_dir": "tracks/k"}], report, bar)
    assert "## Table I" in md and "(plates/plates.md)" in md
    assert "| ground-truth | lss | 100 % |" in md.replace("100%", "100 %") and "| tracker | lss |" in md
    assert json.loads((report / "plates" / "plates.json").read_text())["tracks"] == str(report / "tracks" / "k")
    assert _plates_table(runs, ["passing"], results, [{"tracks_dir": "tracks/k"}], report, bar) == ""
    md = _plates_table(runs, ["plates_10"], [], [], tmp_path / "report2", bar)
    assert "| ground-truth | lss |" in md and "| tracker |" not in md


@pytest.fixture(scope="module")
def kcmk3d_table(plate_runs, tmp_path_factory):
    """Table I on kcmk3d's own tracks of plates_10 (640×480): the whole pipeline, from the video."""
    run = plate_runs("plates_10")
    out = tmp_path_factory.mktemp("kcmk3d")
    assert main(["run", str(run), "--method", "kcmk3d", "-o", str(out / "tracks")]) == 0
    assert main(["plates", str(run), "-o", str(out / "t1"), "--tracks", str(out / "tracks")]) == 0
    return json.loads((out / "t1" / "plates.json").read_text())["modes"]["tracker"]["methods"]["lss"]


@pytest.mark.gl
@pytest.mark.slow
def test_table1_on_kcmk3d_tracks_identifies_all_ten_plates(kcmk3d_table):
    """Tracker mode on kcmk3d's tracks, the whole pipeline: measured all 10 vehicles, rank-1 100 %,
    worst margin +0.288 (01 against 10, the EU pair that limits ground-truth mode too).  Vehicle 04
    was never born while its drawn colour was the asphalt's grey (docs/plates.md §7)."""
    assert len(kcmk3d_table["labels"]) == 10, kcmk3d_table["labels"]
    assert kcmk3d_table["rank1"] == 1.0, kcmk3d_table["margins"]
    assert kcmk3d_table["worst_margin"] >= 0.2, kcmk3d_table["margins"]
