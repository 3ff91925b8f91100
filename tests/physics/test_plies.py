"""A held ply's figures: strain and gripper loads count as held for `HELD_S`, so one frame's snap
of the particle model is no tear-away, and a pull that lasts is; a torn ply leaves the grippers
that tore it, and once nobody holds it, it contacts itself."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import Delaunay
from scipy.spatial.transform import Rotation

from pipeline.geometry.pose import pose
from pipeline.physics.fabric import Cloth, FabricMaterial
from pipeline.physics.plies import HELD_S, Held, PlyState, second_bar_footprint

FRAME_S = 1.0 / 60.0


class Trace:
    """A cloth that reports the strain and loads it is told to, frame by frame."""

    def __init__(self):
        self.strain, self.loads = 0.0, {"rob1": 10.0}

    def max_strain(self):
        return self.strain

    def gripper_loads_N(self):
        return dict(self.loads)

    def sag_mm(self):
        return 50.0


def held_ply(cloth) -> PlyState:
    state = PlyState(name="P1", index=0, cloth=cloth, material=SimpleNamespace(max_strain=0.03),
                     grips={"rob1": Held(None, SimpleNamespace(holding_force_N=100.0), None, 100.0)}, goal_C_m=np.zeros((1, 3)),
                     form_C_m=None, nodes_2d_mm=np.zeros((1, 2)), X_PC_mm=np.eye(4), nodes_3d_P_mm=np.zeros((1, 3)),
                     direction_deg=0.0, lost_mm=100.0)
    state.phase = "held"
    return state


def play(state, cloth, frames, strain=0.005, load=10.0, t0=0.0):
    for k in range(frames):
        cloth.strain, cloth.loads = strain, {"rob1": load}
        state.measure(t0 + k * FRAME_S)
    return t0 + frames * FRAME_S


def test_a_one_frame_snap_is_no_tear_away():
    cloth = Trace()
    state = held_ply(cloth)
    t = play(state, cloth, 30)
    t = play(state, cloth, 1, strain=0.062, load=400.0, t0=t)      # one frame: far past both limits
    play(state, cloth, 30, t0=t)
    assert not state.broke_away
    assert state.max_strain == pytest.approx(0.005) and state.max_load_N == pytest.approx(10.0)


@pytest.mark.parametrize("strain, load", [(0.04, 10.0), (0.005, 150.0)])
def test_a_pull_held_past_its_limit_tears_the_ply_away(strain, load):
    cloth = Trace()
    state = held_ply(cloth)
    t = play(state, cloth, 30)
    play(state, cloth, int(np.ceil(HELD_S / FRAME_S)) + 1, strain=strain, load=load, t0=t)
    assert state.broke_away
    assert state.max_strain == pytest.approx(strain) and state.max_load_N == pytest.approx(load)


class TeamTrace(Trace):
    """A team's cloth: loads per robot, and which robots let go of it."""

    def __init__(self):
        super().__init__()
        self.loads, self.released = {"rob1": 10.0, "rob2": 10.0}, []
        self.x = np.zeros((1, 3))
        self.self_contact = False

    def release(self, robot):
        self.released.append(robot)

    def contact_itself(self, on):
        self.self_contact = on


def held_by_team(cloth) -> PlyState:
    state = held_ply(cloth)
    state.grips = {r: Held(None, SimpleNamespace(holding_force_N=100.0), None, 100.0) for r in ("rob1", "rob2")}
    state.held_by = {"rob1", "rob2"}
    return state


@pytest.mark.parametrize("strain, loads, kept", [
    (0.04, {"rob1": 30.0, "rob2": 20.0}, {"rob2"}),   # stretched: it stays on the less loaded bar
    (0.005, {"rob1": 40.0, "rob2": 150.0}, {"rob1"}),  # one bar overloaded: the ply leaves that one
    (0.005, {"rob1": 120.0, "rob2": 150.0}, set()),    # both: it falls
])
def test_a_torn_ply_leaves_the_grippers_that_tore_it(strain, loads, kept):
    cloth = TeamTrace()
    state = held_by_team(cloth)
    t = 0.0
    for k in range(int(np.ceil(HELD_S / FRAME_S)) + 2):
        cloth.strain, cloth.loads = strain, dict(loads)
        state.measure(t + k * FRAME_S)
        if state.broke_away:
            break
    assert state.broke_away
    assert state.held_by == kept and sorted(cloth.released) == sorted({"rob1", "rob2"} - kept)
    assert state.phase == ("held" if kept else "settling")
    assert cloth.self_contact == (not kept)      # a ply nobody holds keeps its flaps off its own layer


def _rolled(p, degrees):
    """A TCP pose at ``p`` (m) rolled ``degrees`` about its bar (the flat u axis)."""
    return pose(p, Rotation.from_euler("x", degrees, degrees=True).as_matrix())


def _team_with_second_bar(rims: dict, X: dict, across_mm: float, material: FabricMaterial, steps: int = 0,
                          on_the_line: bool = True):
    """A team's flat ply 1000 mm along its 120 mm bars and ``across_mm`` across them, on the 60 mm
    cloth: ``rims`` robot → (its bar's flat centre, its second bar's or None), grasped flat at 1 m,
    then driven to the TCP poses ``X`` for ``steps`` frames (``on_the_line`` False: the second bar
    carried rigidly beside its TCP). The `PlyState` and the cloth's largest strain on the way."""
    bar = SimpleNamespace(length_mm=1000.0, width_mm=120.0, holding_force_N=300.0)
    u, v = np.meshgrid(np.linspace(0, 1000, 11), np.linspace(0, across_mm, int(round(across_mm / 100.0)) + 1),
                       indexing="ij")
    uv = np.column_stack([u.ravel(), v.ravel()])
    cloth = Cloth(uv, Delaunay(uv).simplices, material, resolution_mm=60.0, damping_per_s=3.0)
    cloth.lay_flat(np.eye(3), [0.0, 0.0, 1.0])
    grips = {r: Held(SimpleNamespace(grip_point_2d=c, grip_axis_2d=[1.0, 0.0],
                                     second_bar=None if s is None else SimpleNamespace(grip_point_2d=s)),
                     bar, None if s is None else bar, 300.0) for r, (c, s) in rims.items()}
    state = PlyState("P1", 0, cloth, SimpleNamespace(max_strain=0.03, thickness_m=material.thickness_m), grips,
                     np.zeros((cloth.n_particles, 3)), None, uv, np.eye(4), np.zeros((len(uv), 3)), 0.0, 100.0)
    for robot, (centre, _) in rims.items():
        state.grasp(robot, pose([centre[0] / 1000.0, centre[1] / 1000.0, 1.0]), None, None)
    if not on_the_line:
        state.second_pins.clear()
    strain = 0.0
    for _ in range(steps):
        state.drive(0.0, lambda robot, t: X[robot])
        cloth.step(1.0 / 60.0)
        strain = max(strain, cloth.max_strain())
    return state, strain


def test_a_team_s_second_bar_keeps_to_the_line_between_the_bars_where_held_rigidly_it_would_tear_the_ply():
    # a 1.4 m wide ply: rob1's bar at one rim, its second bar 0.5 m in, rob2's bar at the other rim;
    # both TCPs then tilt 20° about their bars, as above a concave tool, 6 mm closer than flat
    rims = {"rob1": ([500.0, 60.0], [500.0, 560.0]), "rob2": ([500.0, 1340.0], None)}
    X = {"rob1": _rolled([0.5, 0.063, 1.0], 20.0), "rob2": _rolled([0.5, 1.337, 1.0], -20.0)}
    strains = {}
    for on_the_line in (True, False):
        state, _ = _team_with_second_bar(rims, X, 1400.0, FabricMaterial(0.3, 2.7e-4, 0.0003, 0.03), 120, on_the_line)
        strains[on_the_line] = state.cloth.max_strain()
        if on_the_line:
            assert np.linalg.norm(state.second_bar_shift("rob1")) > 0.01   # it moved on its stroke
    assert strains[False] > 0.03 and strains[True] < 0.01


HEAVY_NCF = FabricMaterial(0.6, 1.27e-3, 0.0006, 0.03)


def _rims_beside(main_v_mm: float, second_v_mm: float, rolled_deg: float = 0.0) -> tuple[dict, dict]:
    """A 0.8 m wide ply's rims: rob1's bar at ``main_v_mm`` across, its second bar at ``second_v_mm``,
    rob2's bar at 740 mm; their TCPs rolled ``rolled_deg`` about their bars (opposite ways, as above a
    curved tool), rob1's 4 mm closer."""
    rims = {"rob1": ([500.0, main_v_mm], [500.0, second_v_mm]), "rob2": ([500.0, 740.0], None)}
    X = {"rob1": _rolled([0.5, main_v_mm / 1000.0 + 0.004, 1.0], rolled_deg),
         "rob2": _rolled([0.5, 0.74, 1.0], -rolled_deg)}
    return rims, X


@pytest.mark.parametrize("second_v_mm, carried", [(200.0, True), (250.0, False)])
def test_a_strip_narrower_than_the_cloth_between_a_second_bar_and_its_bar_is_carried_by_the_second_bar(
        second_v_mm, carried):
    # the bar over -10–110 mm across, its second bar 30 mm beyond it or 80 mm: only a strip narrower
    # than the 60 mm spacing goes with the second bar (the cloth has a row of particles in either)
    state, _ = _team_with_second_bar(*_rims_beside(50.0, second_v_mm), 800.0, HEAVY_NCF)
    cloth = state.cloth
    held = cloth.grips["rob1"]
    strip = np.flatnonzero((cloth.uv_mm[:, 1] > 110.0) & (cloth.uv_mm[:, 1] < second_v_mm - 60.0))
    assert strip.size > 0
    assert np.isin(strip, held[state.second_pins["rob1"]]).all() == carried
    assert np.isin(strip, held).any() == carried
    assert second_bar_footprint([500.0, 50.0], [1.0, 0.0], 120.0, ((500.0, second_v_mm), 1000.0, 120.0), 60.0)[2] \
        == pytest.approx(150.0 if carried else 120.0, abs=0.01)


def test_a_second_bar_on_the_line_keeps_its_pins_as_they_lay_where_they_lie_closer_than_its_footprint():
    # the bar over -40–80 mm across (its pins' rows at 0 and 70 mm), its second bar 30 mm beyond it
    # carrying the strip (rows at 130 and 190 mm): their pins' centres lie 10 mm nearer each other than
    # half their widths; rolled 16°, the line must not push them apart by that
    _, strain = _team_with_second_bar(*_rims_beside(20.0, 170.0, rolled_deg=16.0), 800.0, HEAVY_NCF, steps=120)
    assert strain < 0.01
