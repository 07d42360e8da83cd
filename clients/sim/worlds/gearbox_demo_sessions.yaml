# The operator session of `inspect-assist demo` (format: clients/sim/scenarios.py). Kept apart from
# gearbox_sessions.yaml, which the learning corpus and the verification table use.
world: gearbox
scenarios:
  robot_check:
    description: >-
      The housing and both gears are in, the cover still on the table; the operator works from a
      low front view, from which the gears' identifying details and shaft shoulders are not visible
      enough to decide. The small gear, which the detector cannot tell from its look-alike in the
      slot, is confirmed by the operator when asked; the large gear's claim stays insufficient, its
      deficit goes to the robot, the robot looks at the same workpiece from a lattice view (the
      demo's cell renders this scene) and the verifier re-checks the claim there.
    initial: {housing_t5: placed, small_gear_t2: inserted, large_gear_t3: inserted, cover_t5: on_table}
    camera: {yaw_deg: 0, elevation_deg: 45, distance_m: 0.5}
    motions:
      - {kind: static, duration_s: 2.0}
      - {kind: head_bob, duration_s: 4.0}
      - {kind: static, duration_s: 10.0}
      - {kind: head_bob, duration_s: 6.0}
    dialogue:
      - {t_s: 0.3, utterance: q_current_step}
      - {t_s: 4.8, utterance: c_yes_inserted, claim: small_gear_inserted}
      - {t_s: 10.0, utterance: q_why_not}
      - {t_s: 17.5, utterance: q_history}
