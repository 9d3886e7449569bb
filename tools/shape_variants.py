"""Seeded variants of scenarios in which every vehicle draws its own shape.

    python tools/shape_variants.py SCENARIO.yaml [SCENARIO.yaml …] --seeds 101 102 103 104 -o DIR

Most canonical scenarios give their vehicles the preset shapes of their types
(``random_shape: false``), which are exactly the shapes in a 3-D tracker's type library, so a
tracker that picks the right type starts from the true shape.  Each variant written here is the
scenario with ``random_shape: true`` on every vehicle that gives no explicit ``shape`` (its shape
drawn by ``synth.vehicle.sample_shape`` from the seed), the given ``seed`` and the name
``NAME_rSEED``, as ``DIR/NAME_rSEED.yaml``: the same scripted motion with other, seeded shapes (and
plates).  Render them with ``synth render`` or bench them with ``tracker bench --scenario-dir DIR
--scenarios NAME_rSEED …`` (docs/kcmk3d-tracking.md, "Where eq. 6 comes from over the ten, and with
shapes that are not presets").

Every variant is validated as ``synth render`` would validate it before anything is written; a file
is written atomically and an existing file is never replaced.  Exits 1 with the file and the field
named on bad input.
"""
from __future__ import annotations

import argparse
import copy
import os
import sys
import tempfile
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from synth.scenario.errors import ScenarioError  # noqa: E402
from synth.scenario.schema import scenario_from_dict  # noqa: E402
from synth.scenario.yaml_io import read_yaml  # noqa: E402

HEADER = "# written by tools/shape_variants.py: {source} with random_shape on every vehicle, seed {seed}\n"


def variant(data: dict, source: str, seed: int) -> tuple[str, dict]:
    """(file name, scenario dict) of ``data``'s variant with ``seed``; raises ScenarioError."""
    vehicles = data.get("vehicles")
    if not isinstance(vehicles, list):
        raise ScenarioError(source, "vehicles", "a list of vehicles", vehicles)
    out = copy.deepcopy(data)
    for v in out["vehicles"]:
        if isinstance(v, dict) and "shape" not in v:
            v["random_shape"] = True
    out["seed"] = seed
    out["name"] = f"{data.get('name')}_r{seed}"
    scenario_from_dict(out, source=f"{source} (variant with seed {seed})")  # validated as synth render would
    return f"{out['name']}.yaml", out


def write_new(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (staged beside it); an existing file is refused (the link
    fails), never replaced."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.link(tmp, path)  # fails if the file appeared meanwhile: nothing is replaced
    finally:
        os.unlink(tmp)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+", metavar="SCENARIO.yaml")
    ap.add_argument("--seeds", nargs="+", type=int, required=True, metavar="SEED")
    ap.add_argument("-o", "--output", required=True, metavar="DIR")
    args = ap.parse_args(argv)
    out_dir = Path(args.output)
    try:
        planned = []
        for s in args.scenarios:
            data = read_yaml(Path(s))
            for seed in args.seeds:
                name, d = variant(data, s, seed)
                planned.append((out_dir / name, HEADER.format(source=s, seed=seed) + yaml.safe_dump(d, sort_keys=False)))
        names = [p for p, _ in planned]
        if len(set(names)) != len(names):
            raise ValueError("two variants would have the same name: give each scenario and seed once")
        for path, _ in planned:
            if path.exists():
                raise FileExistsError(f"{path}: exists; shape_variants never replaces a file")
        out_dir.mkdir(parents=True, exist_ok=True)
        for path, text in planned:
            write_new(path, text)
            print(path)
    except (ScenarioError, ValueError, OSError) as exc:
        print(f"shape_variants: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
