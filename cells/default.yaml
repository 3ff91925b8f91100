# The default cell: two KR 210 R2700-class robots, each on its own floor track
# parallel to the cell x axis (the mold axis), a flat pick table at low x and the
# mold at high x. Cell frame C: x along the tracks, y across, z up; mm, degrees.
#
#   y = +1800  ==== rob2 track (x 0 .. 7000) ===========================
#                  [ table 3000 x 2400, centre x 1600 ]   [ mold, centre x 5200 ]
#   y = -1800  ==== rob1 track ==========================================
#
# step_seconds: one abstract plan step. The reference model counts pick 1, place 2
# (including the drive to the form) and return 1 steps. One step of 10 s leaves room
# for the slowest timed motion of each on the bundled sample (IK + toppra under the
# URDF's limits, as `--durations kinematic` computes them): pick at most 7.2 s of a
# 10 s slot, place 10.6 s of 20 s, return 5.9 s of 10 s. Stage 4 reports any action
# that does not fit its slot.
schema: layup.cell/1
name: two-robot track cell
step_seconds: 10.0
# clearance_mm: the smallest distance two robots may come to each other, every link and the
# grippers included (pipeline/cell/model.py CellFile; 50 mm is its default). The simulation's
# verdict fails a run whose robots come closer (simulation.json's min_robot_distance_mm).
clearance_mm: 50.0
gripper_library: grippers.yaml
approach_mm: 100
# laydown: a team lays its ply down along the form (first contact at the trough's bottom or the
# crown, then each gripper outward along the surface) instead of lowering it straight; off by
# default, as measured on issue 12's corpus it did not yet improve placement (README, "Measured").
laydown: false
table:
  center: [1600, 0]
  top_z: 850
  size: [3000, 2400]
  spot: [1600, 0]
mold:
  placement: auto
  center: [5200, 0, 1000]
  margin_mm: 300
  thickness_mm: 40
# second_bar: a second snake bar on each robot's tool, on a cross slide beside its SV-2400 (its centre
# line 150-1100 mm from the first bar's), given 150 mm along the TCP's z and 30 deg of swivel so that
# it settles onto a curved form: the third grip of a ply whose shape two bars leave a flap of longer
# than the size rule allows (an L's leg), and one robot's two bars on a ply too wide for one bar
# (pipeline/cell/model.py SecondBarSpec). Parked above the first bar when not used.
robots:
  - name: rob1
    urdf: urdf/kr210_linear.urdf
    base: {position: [0, -1800, 0], rpy_deg: [0, 0, 0]}
    axis: {joint: rail_axis, travel_mm: [0, 7000], velocity_mm_s: 1500, acceleration_mm_s2: 1500}
    tcp_link: tcp
    grippers: [SV-2400]
    second_bar: {gripper: SV-1800, reach_mm: [150, 1100], stroke_mm: 150, swivel_deg: 30, weight_kg: 25}
    # A1 -90 deg turns the arm towards +y (A1 turns clockwise seen from above)
    home_joints: [-1.5708, -1.5708, 1.5708, 0.0, 1.5708, 1.5708]
  - name: rob2
    urdf: urdf/kr210_linear.urdf
    base: {position: [0, 1800, 0], rpy_deg: [0, 0, 0]}
    axis: {joint: rail_axis, travel_mm: [0, 7000], velocity_mm_s: 1500, acceleration_mm_s2: 1500}
    tcp_link: tcp
    grippers: [SV-2400]
    second_bar: {gripper: SV-1800, reach_mm: [150, 1100], stroke_mm: 150, swivel_deg: 30, weight_kg: 25}
    home_joints: [1.5708, -1.5708, 1.5708, 0.0, 1.5708, -1.5708]

# What the simulation's verdict allows (pipeline/cell/model.py ToleranceSpec; these are its
# defaults): the ±2 mm / ±3° of industrial preforming for a draped ply, 5 mm for its worst node.
tolerances:
  placement_mean_mm: 2.0
  placement_max_mm: 5.0
  fibre_deg: 3.0
  slide_mm: 5.0
  lost_mm: 100.0
  overrun_s: 0.5
