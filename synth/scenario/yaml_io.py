"""Scenario files: reading one within the limits of :mod:`synth.safe_yaml`,
loading and listing them, and writing a scenario's resolved form."""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml

from ..safe_yaml import DEFAULT_YAML_LIMITS, YamlLimitError, YamlLimits, load_bounded
from .errors import ScenarioError, Verbatim
from .model import Scenario
from .schema import scenario_from_dict

__all__ = ["read_yaml", "load_scenario", "list_scenarios", "dump_scenario"]


def read_yaml(path: Path, limits: YamlLimits = DEFAULT_YAML_LIMITS) -> Any:
    """The document of a scenario file, read within ``limits`` (synth.safe_yaml):
    size first, then nodes, aliases, depth and scalars while composing."""
    source = str(path)
    try:
        with open(path, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ScenarioError(source, "<file>", "a regular scenario file", Verbatim("a device, pipe or socket"))
            raw = fh.read(limits.max_bytes + 1)
    except FileNotFoundError:
        raise ScenarioError(source, "<file>", "an existing scenario file", Verbatim("no such file")) from None
    except IsADirectoryError:
        raise ScenarioError(source, "<file>", "a scenario file", Verbatim("a directory")) from None
    except OSError as exc:
        raise ScenarioError(source, "<file>", "a readable file", Verbatim(exc.strerror or str(exc))) from None
    if len(raw) > limits.max_bytes:
        raise ScenarioError(source, "<file>", f"a scenario file of at most {limits.max_bytes} bytes",
                            Verbatim(f"{os.path.getsize(path)} bytes"))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(source, "<file>", "UTF-8 text",
                            Verbatim(f"undecodable byte at offset {exc.start}")) from None
    return _parse_text(source, text, limits)


def _parse_text(source: str, text: str, limits: YamlLimits) -> Any:
    try:
        return load_bounded(text, limits)
    except YamlLimitError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "<yaml>"
        raise ScenarioError(source, where, exc.expected, Verbatim(exc.found)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "<yaml>"
        problem = " ".join(p for p in (exc.context, exc.problem) if p)
        raise ScenarioError(source, where, "valid YAML of plain data", Verbatim(problem)) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(source, "<yaml>", "valid YAML of plain data", Verbatim(str(exc))) from None


def load_scenario(path: str | Path, seed: int | None = None) -> Scenario:
    """Load, validate and resolve a scenario file.

    Parameters
    ----------
    path : a YAML file (docs/scenarios.md)
    seed : overrides the file's ``seed``

    Raises
    ------
    ScenarioError : a missing or unreadable file, invalid YAML (with its line), or
        any invalid field (with its path); the message says all of it.
    """
    path = Path(path)
    return scenario_from_dict(read_yaml(path), source=str(path), seed=seed)


def list_scenarios(directory: str | Path) -> list[tuple[Path, str, str]]:
    """``(path, name, description)`` of every ``*.yaml`` scenario in ``directory``,
    sorted by file name; each is fully validated (a broken one raises)."""
    out = []
    for path in sorted(Path(directory).glob("*.yaml")):
        sc = load_scenario(path)
        out.append((path, sc.name, sc.description))
    return out


def dump_scenario(scenario: Scenario) -> str:
    """The resolved scenario as safe YAML, keys in the schema's order (it loads
    back to an equal scenario)."""
    return yaml.safe_dump(scenario.as_dict(), sort_keys=False)
