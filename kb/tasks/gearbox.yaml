# Two-stage gearbox: the 8-part assembly of the INSPECT paper's setting.
# Housings type 5/6, covers type 5/6, gears type 2, 3, 7, 8. Confusable pairs: gear 2/8, gear 3/7,
# cover 5/6, housing 5/6. The reference build uses housing 5, small gear 2, large gear 3, cover 5.
task: gearbox
title: Two-stage gearbox
version: 1

roles: [identity_disambiguation, insertion, containment, slot_relation, gap_visibility,
        boundary_alignment, contact, claim_disambiguation]

role_descriptions:
  identity_disambiguation: a clear view of the part's identifying detail (tooth count, hole pattern or shade)
  insertion: the shaft shoulder that shows how deep the part sits
  containment: the part inside the housing
  slot_relation: the slot or shaft the part sits on
  gap_visibility: the gap band between the cover and the housing rim
  boundary_alignment: the edge where the cover meets the housing
  contact: the contact between the cover and the housing
  claim_disambiguation: the detail that separates this part from its look-alike

# Which perception cue scores each role (keeps perception free of task knowledge).
role_cues:
  identity_disambiguation: identity
  insertion: inside
  containment: inside
  slot_relation: aligned_with
  gap_visibility: gap
  boundary_alignment: aligned_with
  contact: contacting
  claim_disambiguation: identity_margin

parts:
  - id: housing_t5
    name: housing
    kind: housing
    synonyms: [housing five, type five housing, gearbox housing, case, casing, base, box]
    confusable_with: [housing_t6]
    description: the grey type-5 housing with two shafts and four corner holes
    location: flat on the fixture, open side up, shafts pointing up
  - id: housing_t6
    name: type six housing
    kind: housing
    synonyms: [housing six, six housing, other housing]
    confusable_with: [housing_t5]
    description: the type-6 housing; it looks like type 5 but has six holes on the rim
    location: not used in this build; put it back in the bin
  - id: small_gear_t2
    name: small gear
    kind: gear
    synonyms: [pinion, little gear, gear two, type two gear, small wheel]
    confusable_with: [small_gear_t8]
    description: the small type-2 gear with twelve teeth
    location: on the left shaft of the housing
  - id: small_gear_t8
    name: type eight gear
    kind: gear
    synonyms: [gear eight, eight gear]
    confusable_with: [small_gear_t2]
    description: the type-8 gear; same size as gear 2 but with fourteen teeth and a darker shade
    location: not used in this build; put it back in the bin
  - id: large_gear_t3
    name: large gear
    kind: gear
    synonyms: [big gear, gear three, type three gear, wheel, big wheel, main gear]
    confusable_with: [large_gear_t7]
    description: the large type-3 gear with twenty-four teeth
    location: on the right shaft of the housing, meshing with the small gear
  - id: large_gear_t7
    name: type seven gear
    kind: gear
    synonyms: [gear seven, seven gear]
    confusable_with: [large_gear_t3]
    description: the type-7 gear; same size as gear 3 but with a lighter shade and a four-hole web
    location: not used in this build; put it back in the bin
  - id: cover_t5
    name: cover
    kind: cover
    synonyms: [lid, top, cover five, type five cover, cap, top plate]
    confusable_with: [cover_t6]
    description: the type-5 cover plate with four corner holes
    location: on top of the housing, holes over the housing holes
  - id: cover_t6
    name: type six cover
    kind: cover
    synonyms: [cover six, six cover, other lid]
    confusable_with: [cover_t5]
    description: the type-6 cover; it looks like type 5 but has six holes
    location: not used in this build; put it back in the bin

safety:
  - Wear safety glasses while working at the fixture.
  - Do not force a part; if it does not slide in, take it out and check its orientation.

steps:
  - id: S1
    name: Place the housing
    guidance: Put the type-5 housing flat on the fixture with the open side up and both shafts pointing up.
    preconditions: []
    claims: [housing_placed]
    parts: [housing_t5]
    tools: [none]
    safety: Lift the housing with both hands; it is the heaviest part.
    troubleshooting:
      - {problem: the housing rocks on the fixture, fix: turn it until the locating pins drop into the fixture holes}
      - {problem: I am not sure which housing it is, fix: "count the holes on the rim; type 5 has four and type 6 has six"}
  - id: S2
    name: Insert the small gear
    guidance: Slide the small gear onto the left shaft until it sits flush on the shoulder.
    preconditions: [S1]
    claims: [small_gear_inserted]
    parts: [small_gear_t2]
    tools: [none]
    safety: Keep fingers clear of the gear teeth while pushing.
    troubleshooting:
      - {problem: the gear will not slide on, fix: turn it until the keyway lines up with the key}
      - {problem: the gear sits high on the shaft, fix: press it down evenly until it rests on the shoulder}
  - id: S3
    name: Insert the large gear
    guidance: Slide the large gear onto the right shaft, turning it slightly so its teeth mesh with the small gear, until it sits flush.
    preconditions: [S2]
    claims: [large_gear_inserted]
    parts: [large_gear_t3]
    tools: [none]
    safety: Keep fingers clear of the meshing teeth.
    troubleshooting:
      - {problem: the gears do not mesh, fix: rotate the large gear a few degrees back and forth while pushing it down}
      - {problem: the gear is on the wrong shaft, fix: take it off and put it on the right-hand shaft}
  - id: S4
    name: Seat the cover
    guidance: Lower the cover onto the housing with its holes over the housing holes and press until no gap remains along the rim.
    preconditions: [S3]
    claims: [cover_seated]
    parts: [cover_t5]
    tools: [flat palm, rubber mallet if it sticks]
    safety: Press with the flat of your hand; never put fingers between cover and housing.
    troubleshooting:
      - {problem: a gap stays on one side, fix: "lift the cover, check nothing sits high, and lower it again evenly"}
      - {problem: the cover holes do not line up, fix: rotate the cover a quarter turn}

claims:
  - id: housing_placed
    kind: installation
    description: the type-5 housing is on the fixture
    entities: {part: housing_t5}
    clauses:
      - {name: housing_identity, weight: 0.6, roles: {identity_disambiguation: 0.7, claim_disambiguation: 0.3}}
      - {name: housing_presence, weight: 0.4, roles: {containment: 0.5, contact: 0.5}}
    requirement_prior: {identity_disambiguation: 1.0, claim_disambiguation: 0.55, containment: 0.4, contact: 0.4}
    counterfactuals:
      - {family: identity, claim: housing_t6_placed}
      - {family: state_absence, description: no housing on the fixture}
    parent_schema: part_placement
  - id: housing_t6_placed
    kind: installation
    description: the type-6 housing is on the fixture
    entities: {part: housing_t6}
    clauses:
      - {name: housing_identity, weight: 0.6, roles: {identity_disambiguation: 0.7, claim_disambiguation: 0.3}}
      - {name: housing_presence, weight: 0.4, roles: {containment: 0.5, contact: 0.5}}
    requirement_prior: {identity_disambiguation: 1.0, claim_disambiguation: 0.55, containment: 0.4, contact: 0.4}
    counterfactuals:
      - {family: identity, claim: housing_placed}
    parent_schema: part_placement

  - id: small_gear_inserted
    kind: installation
    description: the small gear is fully inserted on the left shaft of the housing
    entities: {part: small_gear_t2, target: housing_t5}
    clauses:
      - {name: gear_identity, weight: 0.5, roles: {identity_disambiguation: 1.0}}
      - {name: gear_relation, weight: 0.5, roles: {insertion: 0.5, slot_relation: 0.3, containment: 0.2}}
    requirement_prior: {identity_disambiguation: 1.0, insertion: 1.0, containment: 0.85, slot_relation: 0.7, claim_disambiguation: 0.55}
    counterfactuals:
      - {family: identity, claim: small_gear_t8_inserted}
      - {family: spatial_relation, description: gear on the wrong shaft}
      - {family: state_absence, description: gear not pushed down to the shoulder}
    slot: [-0.030, 0.0, 0.026]  # the gear's centre on its shaft, workpiece frame (m)
    parent_schema: gear_insertion
  - id: small_gear_t8_inserted
    kind: installation
    description: the type-8 gear is inserted on the left shaft
    entities: {part: small_gear_t8, target: housing_t5}
    clauses:
      - {name: gear_identity, weight: 0.5, roles: {identity_disambiguation: 1.0}}
      - {name: gear_relation, weight: 0.5, roles: {insertion: 0.5, slot_relation: 0.3, containment: 0.2}}
    requirement_prior: {identity_disambiguation: 1.0, insertion: 1.0, containment: 0.85, slot_relation: 0.7, claim_disambiguation: 0.55}
    counterfactuals:
      - {family: identity, claim: small_gear_inserted}
    slot: [-0.030, 0.0, 0.026]  # the gear's centre on its shaft, workpiece frame (m)
    parent_schema: gear_insertion

  - id: large_gear_inserted
    kind: installation
    description: the large gear is fully inserted on the right shaft, meshing with the small gear
    entities: {part: large_gear_t3, target: housing_t5}
    clauses:
      - {name: gear_identity, weight: 0.5, roles: {identity_disambiguation: 1.0}}
      - {name: gear_relation, weight: 0.5, roles: {insertion: 0.5, slot_relation: 0.3, containment: 0.2}}
    requirement_prior: {identity_disambiguation: 1.0, insertion: 1.0, containment: 0.85, slot_relation: 0.7, claim_disambiguation: 0.55}
    counterfactuals:
      - {family: identity, claim: large_gear_t7_inserted}
      - {family: spatial_relation, description: gear on the wrong shaft}
      - {family: state_absence, description: gear not pushed down to the shoulder}
    slot: [0.027, 0.0, 0.025]  # the gear's centre on its shaft, workpiece frame (m)
    parent_schema: gear_insertion
  - id: large_gear_t7_inserted
    kind: installation
    description: the type-7 gear is inserted on the right shaft
    entities: {part: large_gear_t7, target: housing_t5}
    clauses:
      - {name: gear_identity, weight: 0.5, roles: {identity_disambiguation: 1.0}}
      - {name: gear_relation, weight: 0.5, roles: {insertion: 0.5, slot_relation: 0.3, containment: 0.2}}
    requirement_prior: {identity_disambiguation: 1.0, insertion: 1.0, containment: 0.85, slot_relation: 0.7, claim_disambiguation: 0.55}
    counterfactuals:
      - {family: identity, claim: large_gear_inserted}
    slot: [0.027, 0.0, 0.025]  # the gear's centre on its shaft, workpiece frame (m)
    parent_schema: gear_insertion

  - id: cover_seated
    kind: installation
    description: the type-5 cover is seated on the housing with no gap along the rim
    entities: {part: cover_t5, target: housing_t5}
    clauses:
      - {name: cover_identity, weight: 0.3, roles: {identity_disambiguation: 0.7, claim_disambiguation: 0.3}}
      - {name: cover_seating, weight: 0.7, roles: {gap_visibility: 0.5, boundary_alignment: 0.3, contact: 0.2}}
    requirement_prior: {gap_visibility: 1.0, boundary_alignment: 0.9, contact: 0.9, identity_disambiguation: 0.6, claim_disambiguation: 0.4}
    counterfactuals:
      - {family: identity, claim: cover_t6_seated}
      - {family: seating_contact, description: cover resting on top with a gap or tilted}
    parent_schema: cover_seating
  - id: cover_t6_seated
    kind: installation
    description: the type-6 cover is seated on the housing
    entities: {part: cover_t6, target: housing_t5}
    clauses:
      - {name: cover_identity, weight: 0.3, roles: {identity_disambiguation: 0.7, claim_disambiguation: 0.3}}
      - {name: cover_seating, weight: 0.7, roles: {gap_visibility: 0.5, boundary_alignment: 0.3, contact: 0.2}}
    requirement_prior: {gap_visibility: 1.0, boundary_alignment: 0.9, contact: 0.9, identity_disambiguation: 0.6, claim_disambiguation: 0.4}
    counterfactuals:
      - {family: identity, claim: cover_seated}
    parent_schema: cover_seating

counterfactual_families:
  identity: {identity_disambiguation: 1.0, claim_disambiguation: 0.6}
  spatial_relation: {slot_relation: 1.0, insertion: 0.7, containment: 0.7}
  seating_contact: {gap_visibility: 1.0, boundary_alignment: 0.9, contact: 0.9}
  state_absence: {containment: 0.8, insertion: 0.6}
