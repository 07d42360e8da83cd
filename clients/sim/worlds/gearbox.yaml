# Simulated gearbox cell matching kb/tasks/gearbox.yaml (the 8-part two-stage gearbox).
#
# Workpiece frame: origin at the centre of the housing's base on the fixture, x to the right, y away
# from the operator (the lattice's yaw 0 camera looks along +y), z up. Metres and degrees.
# Confusable twins differ by small details only: gear 2 / 8 by tooth count (12 / 14) and shade,
# gear 3 / 7 by shade and a four-hole web, housing and cover 5 / 6 by hole pattern (4 / 6 dark discs)
# and a slight shade. Reveal regions below say which sample points decide each claim role in each
# state; see clients/sim/_schema.py for the region types and clients/sim/_visibility.py for how
# they are scored.
world: gearbox
kb: gearbox
version: 1
description: Two-stage gearbox on a fixture, open housing with two shafts, two gears and a cover.
look_at: [0.0, 0.0, 0.03]
table: {size: [0.6, 0.45, 0.02], color: [0.34, 0.32, 0.30]}
camera: {fov_deg: 40.0, distance_m: 0.45, near_m: 0.02, far_m: 3.0}
lattice:
  yaw_deg: [-45.0, 0.0, 45.0]
  elevation_deg: [30.0, 60.0]
  distance_m: 0.45
  # The hard lattice (headline of `inspect-assist evaluate inspection`): tighter reveal regions and
  # occluders on the lines of sight from the inspected claim's deciding regions, so that a start
  # view decides the claim about as rarely as in the paper's gearbox setups.
  hard: {required_scale: 1.2, min_occluders: 1, max_occluders: 3, occluder_fraction: [0.12, 0.35]}

world_regions:
  fixture_top: {type: rect, center: [0.0, 0.0, 0.0005], size: [0.14, 0.09], grid: [5, 4], required: 0.5}

parts:
  # ---------------------------------------------------------------- housings
  housing_t5:
    color: [0.52, 0.55, 0.58]
    shapes:
    - &housing_shapes
      - {type: box, size: [0.16, 0.11, 0.006], at: [0.0, 0.0, 0.003]}
      - {type: box, size: [0.16, 0.008, 0.044], at: [0.0, -0.051, 0.028]}
      - {type: box, size: [0.16, 0.008, 0.044], at: [0.0, 0.051, 0.028]}
      - {type: box, size: [0.008, 0.094, 0.044], at: [-0.076, 0.0, 0.028]}
      - {type: box, size: [0.008, 0.094, 0.044], at: [0.076, 0.0, 0.028]}
      - {type: cylinder, radius: 0.0095, length: 0.014, at: [-0.030, 0.0, 0.013], color: [0.70, 0.71, 0.73]}
      - {type: cylinder, radius: 0.0055, length: 0.039, at: [-0.030, 0.0, 0.0255], color: [0.78, 0.79, 0.81]}
      - {type: cylinder, radius: 0.0095, length: 0.014, at: [0.027, 0.0, 0.013], color: [0.70, 0.71, 0.73]}
      - {type: cylinder, radius: 0.0055, length: 0.039, at: [0.027, 0.0, 0.0255], color: [0.78, 0.79, 0.81]}
    - {type: holes, name: rim_holes, at: [0.0, 0.0, 0.0505], radius: 0.003, color: [0.07, 0.07, 0.08],
       positions: [[-0.068, -0.051], [0.068, -0.051], [-0.068, 0.051], [0.068, 0.051]]}
    regions: &housing_regions
      identity: {type: features, shape: rim_holes, detail_m: 0.006, min_px: 2.0, required: 0.5}
      walls: {type: perimeter, center: [0.0, 0.0, 0.03], size: [0.16, 0.11], count: 40, required: 0.25,
              detail_m: 0.02, min_px: 3.0}
      base_band: {type: perimeter, center: [0.0, 0.0, 0.003], size: [0.16, 0.11], count: 40, required: 0.25}
      base_corners: {type: perimeter, center: [0.0, 0.0, 0.003], size: [0.16, 0.11], count: 48,
                     corners_only: 0.02, required: 0.25}
      rim_top: {type: perimeter, center: [0.0, 0.0, 0.0502], size: [0.152, 0.102], count: 40, normal: up,
                required: 0.5}
      top_band: {type: perimeter, center: [0.0, 0.0, 0.0475], size: [0.16, 0.11], count: 48, required: 0.35,
                 detail_m: 0.004, min_px: 2.0}
      rim_corners: {type: perimeter, center: [0.0, 0.0, 0.0475], size: [0.16, 0.11], count: 48,
                    corners_only: 0.02, required: 0.35, detail_m: 0.004, min_px: 2.0}
      left_slot: {type: annulus, center: [-0.030, 0.0, 0.0451], r_in: 0.0, r_out: 0.005, rings: 2, count: 6,
                  required: 0.5}
      left_shoulder: {type: annulus, center: [-0.030, 0.0, 0.0201], r_in: 0.0062, r_out: 0.009, rings: 2,
                      count: 12, required: 0.3}
      right_slot: {type: annulus, center: [0.027, 0.0, 0.0451], r_in: 0.0, r_out: 0.005, rings: 2, count: 6,
                   required: 0.5}
      right_shoulder: {type: annulus, center: [0.027, 0.0, 0.0201], r_in: 0.0062, r_out: 0.009, rings: 2,
                       count: 12, required: 0.3}
    states: &housing_states
      placed: {frame: workpiece, occupies: fixture, jitter_m: 0.0}
      on_table: {frame: table, xyz: [0.0, 0.165, 0.0], rpy_deg: [0.0, 0.0, 8.0], occupies: table_housing,
                 jitter_m: 0.01}
  housing_t6:
    color: [0.47, 0.50, 0.54]
    shapes:
      - *housing_shapes
      - {type: holes, name: rim_holes, at: [0.0, 0.0, 0.0505], radius: 0.003, color: [0.07, 0.07, 0.08],
         positions: [[-0.068, -0.051], [0.068, -0.051], [-0.068, 0.051], [0.068, 0.051], [0.0, -0.051],
                     [0.0, 0.051]]}
    regions: *housing_regions
    states: *housing_states

  # ---------------------------------------------------------------- small gears (left shaft)
  small_gear_t2:
    color: [0.80, 0.64, 0.30]
    shapes:
      - {type: cylinder, radius: 0.0195, length: 0.012, at: [0.0, 0.0, 0.006]}
      - {type: teeth, name: teeth, count: 12, radius: 0.0215, size: [0.005, 0.0045, 0.012], at: [0.0, 0.0, 0.006]}
      - {type: cylinder, radius: 0.0085, length: 0.0124, at: [0.0, 0.0, 0.0062], shade: 0.85}
      - {type: holes, positions: [[0.0, 0.0]], radius: 0.0052, at: [0.0, 0.0, 0.0125], color: [0.1, 0.09, 0.07]}
    regions: &small_gear_regions
      identity: {type: features, shape: teeth, detail_m: 0.0045, min_px: 3.0, required: 0.6}
      bottom_band: {type: ring, center: [0.0, 0.0, 0.0015], radius: 0.024, count: 24, required: 0.25,
                    detail_m: 0.003, min_px: 1.5}
      top_face: {type: annulus, center: [0.0, 0.0, 0.0125], r_in: 0.009, r_out: 0.018, rings: 2, count: 12,
                 required: 0.5}
    states: &small_gear_states
      on_table: {frame: table, xyz: [0.13, -0.10, 0.0], jitter_m: 0.01, spin: true}
      partial: {xyz: [-0.030, 0.0, 0.031], occupies: left_shaft, jitter_m: 0.0005, spin: true}
      wrong_slot: {xyz: [0.027, 0.0, 0.020], occupies: right_shaft, jitter_m: 0.0005, spin: true}
      inserted: {xyz: [-0.030, 0.0, 0.020], occupies: left_shaft, jitter_m: 0.0005, spin: true}
  small_gear_t8:
    color: [0.66, 0.52, 0.24]
    shapes:
      - {type: cylinder, radius: 0.0195, length: 0.012, at: [0.0, 0.0, 0.006]}
      - {type: teeth, name: teeth, count: 14, radius: 0.0215, size: [0.005, 0.0038, 0.012], at: [0.0, 0.0, 0.006]}
      - {type: cylinder, radius: 0.0085, length: 0.0124, at: [0.0, 0.0, 0.0062], shade: 0.85}
      - {type: holes, positions: [[0.0, 0.0]], radius: 0.0052, at: [0.0, 0.0, 0.0125], color: [0.1, 0.09, 0.07]}
    regions: *small_gear_regions
    states:
      <<: *small_gear_states
      on_table: {frame: table, xyz: [0.19, -0.10, 0.0], jitter_m: 0.01, spin: true}

  # ---------------------------------------------------------------- large gears (right shaft)
  large_gear_t3:
    color: [0.36, 0.46, 0.62]
    shapes:
      - {type: cylinder, radius: 0.0335, length: 0.010, at: [0.0, 0.0, 0.005]}
      - {type: teeth, name: teeth, count: 24, radius: 0.0355, size: [0.005, 0.0045, 0.010], at: [0.0, 0.0, 0.005]}
      - {type: cylinder, radius: 0.011, length: 0.0104, at: [0.0, 0.0, 0.0052], shade: 0.85}
      - {type: holes, positions: [[0.0, 0.0]], radius: 0.0052, at: [0.0, 0.0, 0.0105], color: [0.1, 0.09, 0.07]}
    regions:
      # no web holes: the identity detail is the plain web where type 7 has its holes
      identity: {type: annulus, center: [0.0, 0.0, 0.0102], r_in: 0.017, r_out: 0.025, rings: 1, count: 8,
                 detail_m: 0.008, min_px: 2.0, required: 0.5}
      bottom_band: &large_bottom_band {type: ring, center: [0.0, 0.0, 0.0015], radius: 0.038, count: 32,
                                       required: 0.25, detail_m: 0.003, min_px: 1.5}
      top_face: &large_top_face {type: annulus, center: [0.0, 0.0, 0.0102], r_in: 0.012, r_out: 0.03, rings: 2,
                                 count: 12, required: 0.5}
    states: &large_gear_states
      on_table: {frame: table, xyz: [-0.14, -0.11, 0.0], jitter_m: 0.01, spin: true}
      partial: {xyz: [0.027, 0.0, 0.031], occupies: right_shaft, jitter_m: 0.0005, spin: true}
      wrong_slot: {xyz: [-0.030, 0.0, 0.020], occupies: left_shaft, jitter_m: 0.0005, spin: true}
      inserted: {xyz: [0.027, 0.0, 0.020], occupies: right_shaft, jitter_m: 0.0005, spin: true}
  large_gear_t7:
    color: [0.47, 0.57, 0.72]
    shapes:
      - {type: cylinder, radius: 0.0335, length: 0.010, at: [0.0, 0.0, 0.005]}
      - {type: teeth, name: teeth, count: 24, radius: 0.0355, size: [0.005, 0.0045, 0.010], at: [0.0, 0.0, 0.005]}
      - {type: cylinder, radius: 0.011, length: 0.0104, at: [0.0, 0.0, 0.0052], shade: 0.85}
      - {type: holes, positions: [[0.0, 0.0]], radius: 0.0052, at: [0.0, 0.0, 0.0105], color: [0.1, 0.09, 0.07]}
      - {type: holes, name: web_holes, at: [0.0, 0.0, 0.0103], radius: 0.0048, color: [0.08, 0.08, 0.09],
         positions: [[0.021, 0.0], [0.0, 0.021], [-0.021, 0.0], [0.0, -0.021]]}
    regions:
      identity: {type: features, shape: web_holes, detail_m: 0.008, min_px: 2.0, required: 0.5}
      bottom_band: *large_bottom_band
      top_face: *large_top_face
    states:
      <<: *large_gear_states
      on_table: {frame: table, xyz: [-0.225, -0.11, 0.0], jitter_m: 0.01, spin: true}

  # ---------------------------------------------------------------- covers
  cover_t5:
    color: [0.66, 0.68, 0.72]
    shapes:
      - &cover_plate {type: box, size: [0.16, 0.11, 0.008], at: [0.0, 0.0, 0.004]}
      - &cover_grip {type: box, size: [0.03, 0.012, 0.006], at: [0.0, 0.0, 0.011], shade: 0.9}
      - {type: holes, name: holes, at: [0.0, 0.0, 0.0081], radius: 0.003, color: [0.07, 0.07, 0.08],
         positions: [[-0.068, -0.051], [0.068, -0.051], [-0.068, 0.051], [0.068, 0.051]]}
    regions: &cover_regions
      identity: {type: features, shape: holes, detail_m: 0.006, min_px: 2.0, required: 0.5}
      top_face: {type: rect, center: [0.0, 0.0, 0.0081], size: [0.14, 0.09], grid: [5, 4], required: 0.5,
                 detail_m: 0.02, min_px: 3.0}
      lower_edge: {type: perimeter, center: [0.0, 0.0, 0.0012], size: [0.16, 0.11], count: 48, required: 0.35,
                   detail_m: 0.004, min_px: 2.0}
      edge: {type: perimeter, center: [0.0, 0.0, 0.004], size: [0.16, 0.11], count: 48, required: 0.35,
             detail_m: 0.004, min_px: 2.0}
    states: &cover_states
      on_table: {frame: table, xyz: [0.2, 0.12, 0.0], rpy_deg: [0.0, 0.0, -10.0], occupies: table_cover_a,
                 jitter_m: 0.01}
      gap: {xyz: [0.0, 0.0, 0.056], rpy_deg: [3.0, 0.0, 0.0], occupies: cover_seat, jitter_m: 0.0005}
      misaligned: {xyz: [0.006, 0.005, 0.0505], rpy_deg: [0.0, 0.0, 9.0], occupies: cover_seat, jitter_m: 0.001}
      seated: {xyz: [0.0, 0.0, 0.050], occupies: cover_seat, jitter_m: 0.0003}
  cover_t6:
    color: [0.61, 0.63, 0.67]
    shapes:
      - *cover_plate
      - *cover_grip
      - {type: holes, name: holes, at: [0.0, 0.0, 0.0081], radius: 0.003, color: [0.07, 0.07, 0.08],
         positions: [[-0.068, -0.051], [0.068, -0.051], [-0.068, 0.051], [0.068, 0.051], [0.0, -0.051],
                     [0.0, 0.051]]}
    regions: *cover_regions
    states:
      <<: *cover_states
      on_table: {frame: table, xyz: [-0.2, 0.12, 0.0], rpy_deg: [0.0, 0.0, 12.0], occupies: table_cover_b,
                 jitter_m: 0.01}

claims:
  housing_placed:
    holds: {part: [placed]}
    sample: {supported: [placed], contradicted: [on_table], twin_state: placed}
    # the clause a person reads the claim's falsity from, by state (the look-alike in place: identity)
    refuted_by:
      housing_identity: [{twin: [placed]}]
      housing_presence: [{part: [on_table, absent], twin: [on_table, absent]}]
    reveal:
      identity_disambiguation:
        - {attach: part, region: identity, when: [placed, on_table]}
        - {attach: world, region: fixture_top, when: [absent]}
      claim_disambiguation:
        - {attach: part, region: walls, when: [placed, on_table]}
      containment:
        - {attach: part, region: base_band, when: [placed]}
        - {attach: world, region: fixture_top, when: [absent, on_table]}
      contact:
        - {attach: part, region: base_corners, when: [placed]}
        - {attach: world, region: fixture_top, when: [absent, on_table]}

  small_gear_inserted:
    holds: {part: [inserted], target: [placed]}
    sample: {supported: [inserted], contradicted: [partial, wrong_slot, on_table], twin_state: inserted}
    refuted_by:
      gear_identity: [{twin: [inserted]}]
      gear_relation: [{part: [partial, wrong_slot, on_table, absent], twin: [partial, wrong_slot, on_table, absent]}]
    reveal:
      identity_disambiguation:
        - {attach: part, region: identity, when: [on_table, partial, wrong_slot, inserted]}
        - {attach: target, region: left_slot, when: [absent, on_table, wrong_slot]}
      insertion:
        - {attach: part, region: bottom_band, when: [partial, inserted]}
        - {attach: target, region: left_shoulder, when: [absent, on_table, wrong_slot]}
      slot_relation:
        - {attach: target, region: left_slot}
      containment:
        - {attach: part, region: top_face, when: [partial, wrong_slot, inserted]}
        - {attach: target, region: left_shoulder, when: [absent, on_table]}

  large_gear_inserted:
    holds: {part: [inserted], target: [placed]}
    sample: {supported: [inserted], contradicted: [partial, wrong_slot, on_table], twin_state: inserted}
    refuted_by:
      gear_identity: [{twin: [inserted]}]
      gear_relation: [{part: [partial, wrong_slot, on_table, absent], twin: [partial, wrong_slot, on_table, absent]}]
    reveal:
      identity_disambiguation:
        - {attach: part, region: identity, when: [on_table, partial, wrong_slot, inserted]}
        - {attach: target, region: right_slot, when: [absent, on_table, wrong_slot]}
      insertion:
        - {attach: part, region: bottom_band, when: [partial, inserted]}
        - {attach: target, region: right_shoulder, when: [absent, on_table, wrong_slot]}
      slot_relation:
        - {attach: target, region: right_slot}
      containment:
        - {attach: part, region: top_face, when: [partial, wrong_slot, inserted]}
        - {attach: target, region: right_shoulder, when: [absent, on_table]}

  cover_seated:
    holds: {part: [seated], target: [placed]}
    sample: {supported: [seated], contradicted: [gap, misaligned, on_table], twin_state: seated}
    refuted_by:
      cover_identity: [{twin: [seated]}]
      cover_seating: [{part: [gap, misaligned, on_table, absent], twin: [gap, misaligned, on_table, absent]}]
    reveal:
      identity_disambiguation:
        - {attach: part, region: identity, when: [on_table, gap, misaligned, seated]}
        - {attach: target, region: rim_top, when: [absent, on_table]}
      claim_disambiguation:
        - {attach: part, region: top_face, when: [on_table, gap, misaligned, seated]}
      gap_visibility:
        - {attach: target, region: top_band, when: [gap, misaligned, seated]}
        - {attach: part, region: lower_edge, when: [gap, misaligned, seated]}
        - {attach: target, region: rim_top, when: [absent, on_table]}
      boundary_alignment:
        - {attach: part, region: edge, when: [gap, misaligned, seated]}
        - {attach: target, region: rim_top, when: [absent, on_table]}
      contact:
        - {attach: target, region: rim_corners, when: [gap, misaligned, seated]}
        - {attach: target, region: rim_top, when: [absent, on_table]}
