# The full evaluation of the short side (HD720, 950 mm), SPEC §6: find a pallet, repeatability,
# placement over the envelope with and without the forks in view, robustness and timing. With
# the ablation variants: the coarse pose alone and no sub-pixel disparity refinement.
#   build/bin/pallet eval scenes/suites/short.yaml scenes/suites/long.yaml --out out/eval --jobs 2
name: short
description: >-
  Short side, HD720 at 950 mm. Detection frames are drawn uniformly within the placement
  envelope (+-25 x +-20 x +-20 mm, yaw +-3 deg) with their own textures and noise.
seed: 1
variants: [full, coarse_only, no_subpixel]
groups:
  - name: short_find
    kind: detection
    scenes:
      - ../short_nominal.yaml
      - ../short_dirty.yaml
      - ../short_collar.yaml
      - ../short_collar_flush.yaml
      - ../short_load.yaml
      - ../short_slats.yaml
      - ../short_forks.yaml
      - ../short_pitch_p2.yaml
      - ../short_raw_distorted.yaml
    expect: found
    frames: 4
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {min_detection_rate: 0.97, max_rms_mm: 0.3, max_rms_yaw_deg: 0.05}
  - name: short_negatives
    kind: detection
    side: short
    scenes:
      - ../short_empty_slot.yaml
      - ../short_fake_face.yaml
      - ../short_boxes.yaml
      - ../short_wrong_side.yaml
    expect: no_pallet
    frames: 4
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {max_false_found: 0, min_detection_rate: 1}
  - name: short_blocked
    kind: detection
    scene: ../short_blocked_left.yaml
    expect: pocket_blocked
    frames: 4
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {max_false_found: 0}
  - name: short_repeatability
    kind: repeatability
    scene: ../short_nominal.yaml
    frames: 10
    require: {max_std_mm: 0.1}
  - name: short_placement
    kind: placement
    scene: ../short_nominal.yaml
    lateral_mm: [-25, -12.5, 0, 12.5, 25]
    vertical_mm: [-20, -10, 0, 10, 20]
    depth_mm: [-20, -10, 10, 20]
    require: {min_detection_rate: 1, max_change_rms_mm: 0.3}
  - name: short_placement_forks
    kind: placement
    scene: ../short_forks.yaml
    lateral_mm: [-25, -12.5, 0, 12.5, 25]
    vertical_mm: [-20, -10, 0, 10, 20]
    depth_mm: [-20, -10, 10, 20]
    require: {min_detection_rate: 1, max_change_rms_mm: 0.3}
  - name: short_lighting
    kind: detection
    scenes:
      - ../short_dim.yaml
      - {base: ../short_nominal.yaml, name: short_exposure_2ms, sensor: {exposure_ms: 2}}
      - {base: ../short_nominal.yaml, name: short_exposure_4ms, sensor: {exposure_ms: 4}}
      - {base: ../short_nominal.yaml, name: short_exposure_16ms, sensor: {exposure_ms: 16}}
      - ../short_overexposed.yaml
    expect: found
    frames: 2
    jitter_mm: [10, 10, 10]
  # Beyond the envelope's +-3 deg (LocalizerOptions): reported as outside_envelope, with the pose.
  - name: short_yaw
    kind: detection
    scenes:
      - {base: ../short_nominal.yaml, name: short_yaw_m5, pallet: {yaw_deg: -5}}
      - {base: ../short_nominal.yaml, name: short_yaw_m4, pallet: {yaw_deg: -4}}
      - {base: ../short_nominal.yaml, name: short_yaw_p4, pallet: {yaw_deg: 4}}
      - {base: ../short_nominal.yaml, name: short_yaw_p5, pallet: {yaw_deg: 5}}
    expect: outside_envelope
    frames: 2
    jitter_mm: [10, 10, 10]
  - name: short_paint
    kind: detection
    scenes: [../short_painted.yaml, ../short_textureless.yaml]
    expect: found
    frames: 2
    jitter_mm: [10, 10, 10]
  - name: short_timing
    kind: timing
    scene: ../short_nominal.yaml
    frames: 3
    timing_repeats: 5
