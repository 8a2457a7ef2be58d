# The HumaSoft group's outer loop on the spring neck, identified from the recorded
# controller signals of data/humasoft/spring-closed-loop (neckid/report/loop_id.py):
# commanded inclination u = C(z) e, e = target - IMU inclination (deg), every period_s;
# the commanded orientation is the target's; the pose goes through the CC IK of the
# spring geometry. Written by:
#   neckid settling --data data/humasoft --identify-loop configs/control/spring-group-loop.yaml --force
law:
  structure: pi-filter
  b: [0.32523167674664927, -0.5278254723486526, 0.21097944071663957]
  a: 0.7492736470616516
  period_s: 0.02
  inclination_max_deg: 40.0
  deg_per_unit: 42.78
  motor_offset_units: 0.13354604715278173
  rad_per_unit: 1.0
fit:
  structure: pi-filter
  segments: 18
  motor_offset_units: 0.13354604715278173
  motor_offset_std_units: 0.00010105078883265256
  pooled:
    structure: pi-filter
    b: [0.32523167674664927, -0.5278254723486526, 0.21097944071663957]
    a: 0.7492736470616516
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.02239478226141059
    held_out_rms_deg_max: 0.03620742413025921
    held_out_rms_deg_mean: 0.02183950827827012
    first_gain: 0.32523167674664927
    ki_per_s: 1.6722703888845252
    gain_at_20_rad_s: 0.3308986231093921
    phase_at_20_rad_s_deg: -17.397173249016646
  structures:
    pi:
      structure: pi
      b: [0.3509865668323466, -0.31746023739080753]
      a: 0.0
      period_s: 0.02
      inclination_max_deg: 40.0
      deg_per_unit: 57.29577951308232
      motor_offset_units: 0.0
      rad_per_unit: 1.0
      rms_deg: 0.04116898329364992
      held_out_rms_deg_max: 0.04671003251918416
      held_out_rms_deg_mean: 0.04111619305776413
      first_gain: 0.3509865668323466
      ki_per_s: 1.6763164720769523
      gain_at_20_rad_s: 0.3443018924415294
      phase_at_20_rad_s_deg: -13.89731164792397
    pi-filter:
      structure: pi-filter
      b: [0.32523167674664927, -0.5278254723486526, 0.21097944071663957]
      a: 0.7492736470616516
      period_s: 0.02
      inclination_max_deg: 40.0
      deg_per_unit: 57.29577951308232
      motor_offset_units: 0.0
      rad_per_unit: 1.0
      rms_deg: 0.02239478226141059
      held_out_rms_deg_max: 0.03620742413025921
      held_out_rms_deg_mean: 0.02183950827827012
      first_gain: 0.32523167674664927
      ki_per_s: 1.6722703888845252
      gain_at_20_rad_s: 0.3308986231093921
      phase_at_20_rad_s_deg: -17.397173249016646
  per_payload:
  - payload_kg: 0.0
    structure: pi-filter
    b: [0.3252632361345286, -0.5274176006221478, 0.21059019360393488]
    a: 0.7478777368355384
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.019558210649728625
    held_out_rms_deg_max: 0.026083415701891356
    held_out_rms_deg_mean: 0.019927097926224727
    first_gain: 0.3252632361345286
    ki_per_s: 1.672963944245756
    gain_at_20_rad_s: 0.3309495678428966
    phase_at_20_rad_s_deg: -17.390830103787753
  - payload_kg: 0.2
    structure: pi-filter
    b: [0.3252123929488856, -0.5274027479825267, 0.21062242522936617]
    a: 0.7480702620999297
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.019515894754012192
    held_out_rms_deg_max: 0.02743959937763603
    held_out_rms_deg_mean: 0.019896607332128505
    first_gain: 0.3252123929488856
    ki_per_s: 1.6734964014192069
    gain_at_20_rad_s: 0.33086624892758965
    phase_at_20_rad_s_deg: -17.392624566178718
  - payload_kg: 0.4
    structure: pi-filter
    b: [0.3252238607544596, -0.5277824768666106, 0.21094655363304415]
    a: 0.7491309644823697
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.021682531665439757
    held_out_rms_deg_max: 0.02479419693440865
    held_out_rms_deg_mean: 0.021773528880518003
    first_gain: 0.3252238607544596
    ki_per_s: 1.671776172692233
    gain_at_20_rad_s: 0.3308799974373796
    phase_at_20_rad_s_deg: -17.39014602717782
  - payload_kg: 0.6
    structure: pi-filter
    b: [0.32521402996765036, -0.5278228910477699, 0.21099181218693755]
    a: 0.7492855521704549
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.0220211524284184
    held_out_rms_deg_max: 0.024943903962066503
    held_out_rms_deg_mean: 0.02211220680037554
    first_gain: 0.32521402996765036
    ki_per_s: 1.6718125300296556
    gain_at_20_rad_s: 0.330855575489528
    phase_at_20_rad_s_deg: -17.389524899997532
  - payload_kg: 0.8
    structure: pi-filter
    b: [0.3252216883880604, -0.5280344133965879, 0.2111723882588514]
    a: 0.7499507131260779
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.0227690929091142
    held_out_rms_deg_max: 0.024694052968620428
    held_out_rms_deg_mean: 0.022826066751965746
    first_gain: 0.3252216883880604
    ki_per_s: 1.6716030977002978
    gain_at_20_rad_s: 0.33088451495903415
    phase_at_20_rad_s_deg: -17.398577938261443
  - payload_kg: 1.0
    structure: pi-filter
    b: [0.3252477092648852, -0.5284300705059427, 0.21150175691219847]
    a: 0.7511456639397842
    period_s: 0.02
    inclination_max_deg: 40.0
    deg_per_unit: 57.29577951308232
    motor_offset_units: 0.0
    rad_per_unit: 1.0
    rms_deg: 0.023211470564282185
    held_out_rms_deg_max: 0.025807833351779448
    held_out_rms_deg_mean: 0.023278899500552192
    first_gain: 0.3252477092648852
    ki_per_s: 1.6715392230754467
    gain_at_20_rad_s: 0.3309488288366446
    phase_at_20_rad_s_deg: -17.416847662740615
  first_command_over_error: {min: 0.3252384615952828, max: 0.3252393208457884, n: 13}
  orientation_follows_target_deg: 0.00015020550696931423
  thesis: {kp: 2.99, ki: 22.744, lam: 0.9, crossover_rad_s: 20.0, gain_at_20_rad_s: 3.567898372243363, phase_at_20_rad_s_deg: -25.135701555763355}
