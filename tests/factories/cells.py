"""Tiny PliesArtifacts built in code, with an exact (analytic) flattening to check against.

A ply is a polygon in the tool's developable coordinates (s across, x along the
axis, mm). On a concave cylinder of radius R (axis = part x through the origin,
plies below it, as in data/make_samples.py) its form is
``(x, -R sin(s/R), -R cos(s/R))``; on a flat tool ``(x, -s, 0)``; both keep (s, x)
counter-clockwise seen from the plies' side. The flat pattern is the (s, x) polygon
moved by a rigid 2-D motion, as a CATIA flattening has its own frame.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay
from shapely.geometry import Point, Polygon

from pipeline.artifacts import Curvature, MaterialProps, Mesh, MinRect, PliesArtifact, Ply, Producer, ToolSurface
from pipeline.cell.model import Cell
from pipeline.geometry.rectangle import min_area_rectangle

RADIUS = 2200.0
SPACING = 50.0

NCF = MaterialProps(
    name="NCF-300", family="DRY_FABRIC", areal_weight_kg_m2=0.3, thickness_mm=0.3, air_permeable=False,
    bending_rigidity_Nm=2.7e-4, max_strain=0.03, friction=0.4, tack_Pa=10.0, source="test",
)
OPEN_UD = MaterialProps(
    name="UD-OPEN", family="DRY_FABRIC", areal_weight_kg_m2=0.15, thickness_mm=0.2, air_permeable=True,
    bending_rigidity_Nm=6e-5, max_strain=0.02, friction=0.4, tack_Pa=0.0, source="test",
)
LEAD = MaterialProps(
    name="LEAD-SHEET", family="DRY_FABRIC", areal_weight_kg_m2=15.0, thickness_mm=1.0, air_permeable=False,
    bending_rigidity_Nm=1e-3, max_strain=0.03, friction=0.4, tack_Pa=10.0, source="test: implausibly heavy, for the weight rule",
)


def rectangle(across: float, along: float, centre=(0.0, 1000.0)) -> Polygon:
    s, x = centre
    return Polygon([(s - across / 2, x - along / 2), (s + across / 2, x - along / 2),
                    (s + across / 2, x + along / 2), (s - across / 2, x + along / 2)])


def l_shape(across: float, along: float, notch_across: float, notch_along: float, centre=(0.0, 1000.0)) -> Polygon:
    """A rectangle with its (+s, +x) corner cut away."""
    s, x = centre
    w, h = across / 2, along / 2
    return Polygon([(s - w, x - h), (s + w, x - h), (s + w, x + h - notch_along), (s + w - notch_across, x + h - notch_along),
                    (s + w - notch_across, x + h), (s - w, x + h)])


def cylinder_form(sx: np.ndarray) -> np.ndarray:
    phi = sx[:, 0] / RADIUS
    return np.column_stack([sx[:, 1], -RADIUS * np.sin(phi), -RADIUS * np.cos(phi)])


def plane_form(sx: np.ndarray) -> np.ndarray:
    return np.column_stack([sx[:, 1], -sx[:, 0], np.zeros(len(sx))])


class FlatMotion:
    """The rigid 2-D motion from developable (s, x) to the ply's flat frame."""

    def __init__(self, angle_deg: float, offset=(120.0, -340.0)):
        a = np.radians(angle_deg)
        self.R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        self.offset = np.asarray(offset, dtype=float)

    def forward(self, sx: np.ndarray) -> np.ndarray:
        return sx @ self.R.T + self.offset

    def inverse(self, uv: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(uv) - self.offset) @ self.R


def default_motion(index: int) -> FlatMotion:
    """The flat frame of ply ``index`` in :func:`make_plies`."""
    return FlatMotion(30.0 + 17.0 * index)


def make_ply(name: str, index: int, shape: Polygon, *, tool: str = "cylinder", material: str = "NCF-300",
             motion: FlatMotion | None = None, curvature_class: str | None = None) -> Ply:
    motion = motion or default_motion(index)
    form = cylinder_form if tool == "cylinder" else plane_form
    boundary = np.asarray(shape.exterior.segmentize(SPACING).coords)[:-1]
    lo_s, lo_x, hi_s, hi_x = shape.bounds
    gs, gx = np.meshgrid(np.arange(lo_s, hi_s, SPACING), np.arange(lo_x, hi_x, SPACING))
    inner = np.column_stack([gs.ravel(), gx.ravel()])
    inner = inner[[shape.buffer(-SPACING / 4).contains(Point(p)) for p in inner]]
    sx = np.vstack([boundary, inner])
    triangles = Delaunay(sx).simplices
    keep = [shape.buffer(1e-6).contains(Point(sx[t].mean(axis=0))) for t in triangles]
    triangles = triangles[np.asarray(keep)]
    # counter-clockwise in 2-D, as the plybook's flat patterns are
    a, b, c = (sx[triangles[:, k]] for k in range(3))
    cw = ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0]) < 0
    triangles[cw] = triangles[cw][:, ::-1]
    nodes_2d = motion.forward(sx)
    nodes_3d = form(sx)
    rect = min_area_rectangle(nodes_2d)
    if tool == "cylinder":
        curvature = Curvature(class_=curvature_class or "single", radius_mm=RADIUS, axis=[1.0, 0.0, 0.0], axis_point=[0.0, 0.0, 0.0])
    else:
        curvature = Curvature(class_=curvature_class or "flat", normal=[0.0, 0.0, 1.0])
    n_b = len(boundary)
    return Ply(
        name=name, index=index, sequence=f"Sequence.{index + 1}", material=material, direction_deg=0.0,
        area_m2=shape.area / 1e6, perimeter_mm=shape.length,
        contour_2d=nodes_2d[:n_b].tolist(), contour_3d=nodes_3d[:n_b].tolist(),
        mesh=Mesh(nodes_2d=nodes_2d.tolist(), nodes_3d=nodes_3d.tolist(), triangles=triangles.tolist()),
        curvature=curvature,
        min_rect_2d=MinRect(center=rect.center.tolist(), size=rect.size.tolist(), angle_deg=rect.angle_deg),
    )


def make_plies(shapes: list[Polygon], *, tool: str = "cylinder", materials=(NCF,), material_of=None,
               curvature_of=None) -> PliesArtifact:
    """A PliesArtifact of ``shapes`` (developable polygons); ``material_of``/``curvature_of``: {index: ...}."""
    material_of = material_of or {}
    curvature_of = curvature_of or {}
    plies = [make_ply(f"P{k + 1}", k, shape, tool=tool, material=material_of.get(k, materials[0].name),
                      curvature_class=curvature_of.get(k)) for k, shape in enumerate(shapes)]
    nodes = np.vstack([np.asarray(p.mesh.nodes_3d) for p in plies])
    if tool == "cylinder":
        surface = ToolSurface(kind="cylinder", point=[0.0, 0.0, 0.0], axis=[1.0, 0.0, 0.0], radius_mm=RADIUS, concave=True,
                              bounds_min=nodes.min(axis=0).tolist(), bounds_max=nodes.max(axis=0).tolist())
    else:
        surface = ToolSurface(kind="plane", point=[0.0, 0.0, 0.0], normal=[0.0, 0.0, 1.0],
                              bounds_min=nodes.min(axis=0).tolist(), bounds_max=nodes.max(axis=0).tolist())
    return PliesArtifact(
        producer=Producer(stage="parse"), inputs=[], part="test part", plybook="test.xml",
        materials=list(materials), tool_surface=surface, plies=plies,
    )


def with_rules(cell: Cell, **rules) -> Cell:
    """``cell`` with some of its assignment rules (`AssignSpec` fields) changed."""
    spec = cell.spec.model_copy(update={"assign": cell.spec.assign.model_copy(update=rules)})
    return Cell(cell.path, spec, cell.library)


def without_second_bars(cell: Cell) -> Cell:
    """``cell`` with no robot's second bar (`RobotSpec.second_bar`): two bars per team at most."""
    robots = [robot.model_copy(update={"second_bar": None}) for robot in cell.spec.robots]
    return Cell(cell.path, cell.spec.model_copy(update={"robots": robots}), cell.library)
