# Smoke suite: a few frames of each kind, under a minute on 2 cores; CI runs it (tests/eval) and
# fails when a requirement is not met. The limits sit well above the full suites' figures
# (docs/RESULTS.md) and far below what a broken stage gives (the coarse pose alone is off by
# millimetres, a broken detector finds nothing or finds the negatives).
name: smoke
description: A few frames of each kind on both sides; requirements that a broken stage fails.
seed: 11
groups:
  - name: short_faces
    kind: detection
    scenes: [../short_nominal.yaml, ../short_dirty.yaml]
    expect: found
    frames: 4
    jitter_mm: [20, 15, 15]
    jitter_yaw_deg: 2
    # Without the sub-pixel disparity refinement the depth RMS is about 0.2 mm; without the
    # Ceres refinement y is about 0.5 mm and the status low_confidence.
    require: {min_detection_rate: 1, max_rms_mm: [0.3, 0.3, 0.15], max_worst_mm: 0.8,
              max_rms_yaw_deg: 0.06}
  - name: short_negatives
    kind: detection
    scenes: [../short_empty_slot.yaml, ../short_fake_face.yaml]
    side: short
    expect: no_pallet
    require: {min_detection_rate: 1, max_false_found: 0}
  - name: short_blocked
    kind: detection
    scene: ../short_blocked_left.yaml
    expect: pocket_blocked
    require: {min_detection_rate: 1}
  - name: short_repeatability
    kind: repeatability
    scene: ../short_nominal.yaml
    frames: 3
    require: {max_std_mm: 0.3}
  - name: short_placement
    kind: placement
    scene: ../short_nominal.yaml
    lateral_mm: [-25, 0, 25]
    vertical_mm: [0]
    depth_mm: [20]
    require: {max_change_rms_mm: 0.4}
  - name: long_faces
    kind: detection
    scene: ../long_nominal.yaml
    expect: found
    frames: 2
    jitter_mm: [20, 15, 15]
    require: {min_detection_rate: 1, max_rms_mm: [0.3, 0.3, 0.12]}
  - name: short_timing
    kind: timing
    scene: ../short_nominal.yaml
    frames: 1
    timing_repeats: 3
