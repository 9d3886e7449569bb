"""The small lossless files of a run: JSON, JSON Lines and 16-bit instance masks."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import IO, Any

import cv2
import numpy as np

from ..outputs import OutputError

__all__ = ["write_json", "JsonlWriter", "write_mask"]


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Indented JSON, keys in the order given, one trailing newline."""
    Path(path).write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


class JsonlWriter:
    """One compact JSON object per line (ground_truth.jsonl, tracks.jsonl)."""

    def __init__(self, path: str | os.PathLike[str]):
        self._f: IO[str] = open(path, "w", encoding="utf-8")

    def write(self, obj: Any) -> None:
        self._f.write(json.dumps(obj, separators=(",", ":")) + "\n")

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "JsonlWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_mask(path: str | os.PathLike[str], vehicle_id_px: np.ndarray) -> None:
    """16-bit PNG instance mask: 0 = background, value = vehicle id (lossless)."""
    if not cv2.imwrite(str(path), vehicle_id_px.astype(np.uint16)):
        raise OutputError(f"{path}: could not write the mask")
