"""A particle fabric: XPBD cloth (numpy + numba) with colliders and kinematic gripper pins.

Pure solver, no pybullet (the scene couples it to PyBullet). Units inside:
metres, seconds, kg; positions in the world frame W (the simulation's W is the cell
frame C). The ply's flat pattern is in its own 2-D frame F (the plybook's ``nodes_2d``, mm).

API (what the simulation stage uses)
    material = FabricMaterial.from_props(plies.material(name))        # or FabricMaterial(...)
    cloth = Cloth(nodes_2d_mm, triangles, material, resolution_mm=60, grid_angle_deg=0)
    cloth.lay_flat(R_WF, p_WF)                        # flat pattern on the table
    idx = cloth.grasp(key, X_WG, center_uv_mm, axis_uv, length_mm, width_mm)
    cloth.drive(key, X_WG) | cloth.drive_points(key, p_W)   # every frame, then
    cloth.step(dt, [table, stack])                    # any dt; substeps inside
    cloth.release(key); stack.add_ply(cloth.x, cloth.triangles)   # freeze when settled
    cloth.diverged(), cloth.max_strain(), cloth.gripper_loads_N(), cloth.sag_mm(),
    cloth.interpolate(goal_nodes (n_src, 3)) -> (p, 3)  # e.g. Mesh_3D mapped to W
Colliders in `pipeline.physics.colliders` (the built-in ones only: the substep loop projects onto
them in numba); analytic references (`elastica_cantilever`, `peirce_bending_length`) in
`reference`; `catenary_sag` and the team-spacing rule (`team_catenary`, `team_spacing_limits`,
`recommended_team_inset`) in the pybullet-free `pipeline.cell.spacing` (the robot motions carry
team plies by it).

Modules
    material   `FabricMaterial`: the fabric's constants (SI)
    mesh       the flat pattern remeshed to particles; edges, bending stencils, yarn edges
    bending    Bergou's bending weights and their calibration on the cloth's own mesh
    kernels    the numba substep loop (stretch, bending, contact, friction) and the strain measure
    cloth      `Cloth`: the particle state, grippers, stepping, measures; `warm_up`
    reference  the elastica cantilever and Peirce's bending length

Model (what `Cloth.step` integrates)
- Particles: the ply's flat mesh remeshed to a regular grid of spacing
  ``resolution_mm`` (axes at ``grid_angle_deg`` in F; put one axis along the
  mold axis so the fold lines are grid lines), clipped to the ply's outline
  (shapely), plus the outline's corners and points between them, Delaunay
  triangulated (scipy) and kept inside the outline, no corner left on a single
  triangle (an ear turns over about its far side). Each particle keeps its
  source triangle and barycentric coordinates (`Cloth.interpolate`; located by
  `pipeline.geometry.mapping.locate`, which copes with exporters' sliver triangles).
  Mass: areal weight × a third of the area of each adjacent triangle.
- Stretch: every mesh edge is an XPBD distance constraint. Edges within 20° of
  a grid axis are *structural* (the yarns: compliance 1/tensile_stiffness, in
  effect inextensible); the others are *shear* edges (compliance
  1/shear_stiffness, soft, so the cloth trellises instead of locking).
- Bending: the discrete quadratic (isometric) bending energy of Bergou et al.
  (2006): per interior edge (x0, x1) with opposite vertices (x2, x3),
  ``E_e ∝ 3/(A0 + A1) · |Σ K_i x_i|²`` with cotangent weights K from the flat rest
  state. Its gradient is linear, so each stencil is a linear 3-vector XPBD
  constraint C = Σ K_i x_i (compliance ∝ (A0 + A1)/G). The constant is not taken
  on trust: each cloth bends its own mesh into gentle cylinders about its two
  grid axes and scales the compliance of the stencils along each axis so that
  E = ½ G ∫ κ² dA exactly (the raw energy is 3× that on a regular grid, less
  near free edges; bending about oblique axes is up to ~1.4× stiffer). A hinge
  on the edge of a gripper's footprint gets twice the stiffness, since half of
  its area is held straight (a clamped end). G is the material's per-width
  rigidity (N·m; Peirce G = m_A g c³). Checked against the elastica and the
  Peirce cantilever in tests/physics/test_fabric.py and bench/bench_fabric.py.
- Time stepping: "small steps" XPBD (Macklin et al. 2019): each `step(dt)` is cut
  into substeps of at most ``substep_s`` with ``iterations`` Gauss–Seidel sweeps
  each (multipliers reset per substep); gravity (`pipeline.units.GRAVITY_M_S2`);
  velocity damping ``damping_per_s`` (air, relative to W). The whole substep loop
  runs in one numba call per step.
- Contact: after every sweep each collider pushes particles out to thickness/2
  in front of its surface (so the last sweep's stretch sees the contacts); Coulomb position-based friction (the substep's
  tangential slip is cancelled while below μ × penetration, else shortened by it), plus the material's tack on a ply
  nobody holds (its shear stress τ holds a further τ/m_A·h² of slip per substep: a pressed, released ply stays);
  with ``self_contact=True`` or `Cloth.contact_itself` (off by default: its cost and side effects are in
  `cloth.SELF_CONTACT_SPACINGS`; the simulation turns it on for a ply nobody holds)
  particles that are no neighbours in the flat pattern keep 0.75 mesh spacings apart (a spatial hash), so a
  folded flap rests on the layer under it (a pair found closer when the contact is turned on is parted at 0.1 m/s,
  not thrown apart in one substep); the push-out becomes at most 0.1 m/s of outward speed (a particle found deep in
  a surface, e.g. one a gripper had pressed into it, is not launched).
- Grippers: `grasp` pins the particles under a rectangular footprint (infinite
  mass), `drive` moves them rigidly with the gripper pose (interpolated linearly
  over the substeps of the next step), `drive_points` sets their targets
  directly (a deformable gripper), `release` frees them. Loads from the
  constraint multipliers (λ∇C/h²) on the pinned particles plus their weight.

Settings: the defaults ``substep_s = 1/2400``, ``iterations = 2`` (stretch
sweeps), ``bend_iterations = 1`` keep the numerical stretch of a held 2 m ply
near 0.2 % (the error falls as substep² / iterations); a ply nobody holds (falling,
settling) steps at ``free_substep_s = 1/600``; the bench's resolution
study supports ``resolution_mm`` 60–70 for whole plies. Quasi-static checks of
stiff bending on fine meshes (the cantilever at 10–20 mm) need many sweeps of
both (``substep_s=1/600, iterations=30, bend_iterations=30``): Gauss–Seidel
converges slowly there.
"""

from pipeline.physics.fabric.bending import bending_energy_ratio
from pipeline.physics.fabric.cloth import Cloth, under_footprint, warm_up
from pipeline.physics.fabric.material import FabricMaterial
from pipeline.physics.fabric.mesh import clear_remesh_cache, remesh
from pipeline.physics.fabric.reference import elastica_cantilever, peirce_bending_length

__all__ = [
    "FabricMaterial", "Cloth", "under_footprint", "remesh", "clear_remesh_cache", "bending_energy_ratio",
    "elastica_cantilever", "peirce_bending_length", "warm_up",
]
