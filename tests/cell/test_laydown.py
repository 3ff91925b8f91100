"""The lay-down along the form: where a team's ply touches first and how its grippers roll it out."""

import numpy as np
import pytest

from pipeline.cell.laydown import first_contact, laydown
from pipeline.geometry.surface import Surface

R = 1200.0


def _cylinder(concave: bool, axis=(0.0, 1.0, 0.0), up=(0.0, 0.0, 1.0)) -> Surface:
    """A cylinder of radius R whose lowest (concave) or highest (convex) line passes through the origin."""
    up = np.asarray(up, float)
    centre = R * up if concave else -R * up
    return Surface.cylinder(centre, axis, R, concave, -up if concave else up)


def _on(surface: Surface, s_mm: float) -> np.ndarray:
    """The point of ``surface`` at arc length ``s_mm`` across it from its reference line."""
    return surface.points(np.array([[s_mm, 0.0]]))[0]


def _clearance(surface: Surface, grip: np.ndarray, front: np.ndarray, samples: int = 30) -> float:
    """The least height (mm) above ``surface`` of the straight fabric from the contact ``front`` to ``grip``."""
    s = np.linspace(0.05, 1.0, samples)
    line = front[None] + s[:, None] * (grip - front)[None]
    return float(surface.heights(line).min())


@pytest.mark.parametrize("concave", [True, False])
def test_a_symmetric_section_is_laid_from_its_middle(concave):
    surface = _cylinder(concave)
    a, b = _on(surface, -500.0), _on(surface, 500.0)
    assert first_contact(surface, a, b) == pytest.approx(0.5)
    path = laydown(surface, a, b)
    np.testing.assert_allclose(path[-1], [a, b])
    spacing = np.linalg.norm(path[:, 1] - path[:, 0], axis=1)
    chord = np.linalg.norm(b - a)
    # the grips never pull the 1000 mm of fabric between them straight
    assert spacing.max() < 1000.0 - 5.0
    assert spacing.min() < chord if concave else spacing.max() > chord
    front = _on(surface, 0.0)
    for grip in path[0]:  # at first contact each side's free fabric is clear of the form
        assert _clearance(surface, grip, front) > 0.0 and surface.heights(grip[None])[0] > 50.0


def test_a_section_up_a_trough_wall_starts_at_its_lower_rim_and_a_convex_flank_at_its_upper():
    trough, crown = _cylinder(True), _cylinder(False)
    assert first_contact(trough, _on(trough, 100.0), _on(trough, 900.0)) == pytest.approx(0.0)
    assert first_contact(trough, _on(trough, 900.0), _on(trough, 100.0)) == pytest.approx(1.0)
    assert first_contact(crown, _on(crown, 100.0), _on(crown, 900.0)) == pytest.approx(0.0)
    path = laydown(trough, _on(trough, 100.0), _on(trough, 900.0))
    # the lower grip lays its rim first and stays there; the upper one rolls the rest up the wall
    np.testing.assert_allclose(path[:, 0], np.repeat(_on(trough, 100.0)[None], len(path), axis=0), atol=1e-9)
    heights = [_clearance(trough, grip, _on(trough, 100.0 + 800.0 * k / (len(path) - 1)))
               for k, grip in enumerate(path[:-1, 1])]
    assert min(heights) > 0.0


def test_a_level_plane_is_laid_from_its_middle_and_an_inclined_one_from_its_lower_rim():
    level = Surface.plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    assert first_contact(level, np.array([-400.0, 0.0, 0.0]), np.array([400.0, 0.0, 0.0])) == pytest.approx(0.5)
    normal = np.array([0.0, np.sin(0.3), np.cos(0.3)])
    inclined = Surface.plane([0.0, 0.0, 0.0], normal, first_hint=[0.0, 1.0, 0.0])
    a, b = inclined.points(np.array([[-400.0, 0.0], [400.0, 0.0]]))
    low = 0.0 if a[2] < b[2] else 1.0
    assert first_contact(inclined, a, b) == pytest.approx(low)


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.6, 0.8, 0.0), (0.0, 0.6, 0.8)])
def test_the_lay_down_follows_axes_in_any_direction(axis):
    up = np.array([0.0, 0.0, 1.0])
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    surface = Surface.cylinder(R * up, axis, R, True, -up)
    st = surface.st(np.zeros((1, 3)))[0]
    a, b = surface.points(np.array([st + [-450.0, 0.0], st + [450.0, 0.0]]))
    path = laydown(surface, a, b)
    np.testing.assert_allclose(path[-1], [a, b], atol=1e-6)
    # every stage holds both grips on the plies' side of the form, and each free span shorter than its arc
    assert (surface.heights(path.reshape(-1, 3)) >= -1e-6).all()
    spans = np.linalg.norm(path[:, 1] - path[:, 0], axis=1)
    assert (spans <= 900.0).all()
