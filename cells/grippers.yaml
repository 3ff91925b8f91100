# The gripper library: every gripper layup knows of. A cell mounts some of them
# (cells/*.yaml, robots[].grippers); the assignment names the library's other
# grippers when only they could take a ply.
#
# Figures are ESTIMATES for grippers of the kind used in automated dry-fibre
# preforming (segmented "snake" suction bars, volume-flow (low-vacuum, high-flow)
# bars, needle grippers); each entry's `source` says how its numbers were reached.
# Lengths mm, masses kg, forces N, times s.
# `families`: the handling classes a gripper may touch (DRY_FABRIC, PREPREG), as parse
# resolves every material's (pipeline/plybook/materials.py); a fibre architecture
# (UD, NCF, woven) is no handling class. What else a gripper may take follows from the
# material's properties: air permeability (`air_permeable_ok`), areal weight against
# the holding force (`holding_force_N`), bending length against the overhang.
schema: layup.grippers/1
grippers:
  - name: SV-1800
    kind: snake
    method: vacuum
    length_mm: 1800
    width_mm: 120
    deformable: true
    min_bend_radius_mm: 900
    weight_kg: 35
    load_capacity_kg: 12
    holding_force_N: 250
    air_permeable_ok: false
    families: [DRY_FABRIC, PREPREG]
    pick_seconds: 3.0
    place_seconds: 4.0
    source: >-
      estimate: a bar of 18 segments x 100 mm carrying suction cups, each segment tilting
      against its neighbours (bends down to R 900 mm); mass of an aluminium bar with
      ejectors; holding force from -20 kPa on about 6 % of the footprint (cups on a
      binder-stabilised fabric leak); times: vacuum build-up/release plus the drape-down
      of the segments
  - name: SV-2400
    kind: snake
    method: vacuum
    length_mm: 2400
    width_mm: 120
    deformable: true
    min_bend_radius_mm: 900
    weight_kg: 47
    load_capacity_kg: 16
    holding_force_N: 330
    air_permeable_ok: false
    families: [DRY_FABRIC, PREPREG]
    pick_seconds: 3.0
    place_seconds: 4.0
    source: >-
      estimate: the SV-1800 bar lengthened to 24 segments x 100 mm, so that a 2.2 m ply is
      held to within 2 bending lengths (2 x 45 mm for a 300 g/m^2 NCF) of its ends; mass,
      load capacity and holding force scaled with the length (35 kg x 24/18 = 47 kg; cups
      and ejectors per segment as on SV-1800: 250 N x 24/18 = 330 N); same segment joints,
      so the same R 900 mm bend; times as SV-1800 (the vacuum is built per segment, in
      parallel). 47 kg with the 0.15 m adapter is well within a KR 210's 210 kg payload.
  - name: VF-1800
    kind: snake
    method: volume_flow
    length_mm: 1800
    width_mm: 120
    deformable: true
    min_bend_radius_mm: 900
    weight_kg: 42
    load_capacity_kg: 12
    holding_force_N: 200
    air_permeable_ok: true
    families: [DRY_FABRIC]
    pick_seconds: 2.5
    place_seconds: 4.0
    source: >-
      estimate: the SV-1800 bar with a side-channel blower (high volume flow, low vacuum)
      instead of ejectors, so it holds air-permeable fabrics; heavier by the blower and
      ducts; holding force on open fabric lower than vacuum on a tight one
  - name: NG-600
    kind: needle
    method: needles
    length_mm: 600
    width_mm: 200
    deformable: false
    weight_kg: 18
    load_capacity_kg: 6
    holding_force_N: 120
    air_permeable_ok: true
    families: [DRY_FABRIC]
    pick_seconds: 2.0
    place_seconds: 3.0
    source: >-
      estimate: a rigid plate of needle modules (needles driven in at an angle, pulled back
      to release); rigid, so only flat plies or straight lines of a curved one; holding
      force of the order of a few N per needle module
