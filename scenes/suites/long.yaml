# The full evaluation of the long side (HD1080, 1350 mm), SPEC §6, like short.yaml.
#   build/bin/pallet eval scenes/suites/short.yaml scenes/suites/long.yaml --out out/eval --jobs 2
name: long
description: >-
  Long side, HD1080 at 1350 mm. Detection frames are drawn uniformly within the placement
  envelope (+-25 x +-20 x +-20 mm, yaw +-3 deg) with their own textures and noise.
seed: 2
variants: [full, coarse_only, no_subpixel]
groups:
  - name: long_find
    kind: detection
    scenes:
      - ../long_nominal.yaml
      - ../long_load.yaml
      - ../long_forks.yaml
      - ../long_zed_rig.yaml
      - {base: ../long_nominal.yaml, name: long_dirty, pallet: {material: wood_dirty}}
      - {base: ../long_nominal.yaml, name: long_slats, pallet: {material: slats}}
      - {base: ../long_nominal.yaml, name: long_collar, collar: {present: true, flush: true}}
    expect: found
    frames: 3
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {min_detection_rate: 0.95, max_rms_mm: 0.3, max_rms_yaw_deg: 0.05}
  - name: long_negatives
    kind: detection
    side: long
    scenes:
      - {base: ../long_nominal.yaml, name: long_empty_slot, pallet: {present: false}}
      - {base: ../long_nominal.yaml, name: long_fake_face, pallet: {fake_face: true}}
      - {base: ../long_nominal.yaml, name: long_wrong_side,
         pallet: {side: short}, rack: {bay_width_mm: 2700}, neighbours: {offsets_mm: [-900, 900]}}
    expect: no_pallet
    frames: 3
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {max_false_found: 0, min_detection_rate: 1}
  - name: long_blocked
    kind: detection
    scene: ../long_blocked_right.yaml
    expect: pocket_blocked
    frames: 3
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {max_false_found: 0}
  - name: long_repeatability
    kind: repeatability
    scene: ../long_nominal.yaml
    frames: 10
    require: {max_std_mm: 0.1}
  - name: long_placement
    kind: placement
    scene: ../long_nominal.yaml
    lateral_mm: [-25, -12.5, 0, 12.5, 25]
    vertical_mm: [-20, 0, 20]
    depth_mm: [-20, 20]
    require: {min_detection_rate: 1, max_change_rms_mm: 0.3}
  - name: long_placement_forks
    kind: placement
    scene: ../long_forks.yaml
    lateral_mm: [-25, -12.5, 0, 12.5, 25]
    vertical_mm: [-20, 0, 20]
    depth_mm: [-20, 20]
    require: {min_detection_rate: 1, max_change_rms_mm: 0.3}
  - name: long_robustness
    kind: detection
    scenes:
      - {base: ../long_nominal.yaml, name: long_dim, sensor: {exposure_ms: 1.1}}
      - {base: ../long_nominal.yaml, name: long_exposure_16ms, sensor: {exposure_ms: 16}}
      - {base: ../long_nominal.yaml, name: long_painted, pallet: {material: painted}}
      - {base: ../long_nominal.yaml, name: long_textureless, pallet: {material: textureless}}
    expect: found
    frames: 2
    jitter_mm: [10, 10, 10]
  # Beyond the envelope's +-3 deg (LocalizerOptions): reported as outside_envelope, with the pose.
  - name: long_yaw
    kind: detection
    scenes:
      - {base: ../long_nominal.yaml, name: long_yaw_m5, pallet: {yaw_deg: -5}}
      - {base: ../long_nominal.yaml, name: long_yaw_p5, pallet: {yaw_deg: 5}}
    expect: outside_envelope
    frames: 2
    jitter_mm: [10, 10, 10]
  - name: long_timing
    kind: timing
    scene: ../long_nominal.yaml
    frames: 3
    timing_repeats: 5
