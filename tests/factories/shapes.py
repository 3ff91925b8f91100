"""Analytic test shapes, meshed with the sample generator's mesher (data/make_samples.py)."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

_spec = importlib.util.spec_from_file_location(
    "make_samples", Path(__file__).resolve().parents[2] / "data" / "make_samples.py")
make_samples = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("make_samples", make_samples)
_spec.loader.exec_module(make_samples)


def on_cylinder(sx: np.ndarray, radius: float) -> np.ndarray:
    """(s, x) developable → concave cylinder about +X (the sample's convention), (n, 3)."""
    return make_samples.ConcaveCylinder(radius_mm=radius, station_mm=0.0).to_form(sx)


def rotation(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
