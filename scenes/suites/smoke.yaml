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
  # Issue 18's drop-off (scenes/suites/rack.yaml has the full suite): the beam's edge, a box in
  # the slot occupied, a slot before a flat wall never free. The beam's limits hold single
  # frames, so they sit above the worst frame of rack_accuracy_table --lights (docs/RESULTS.md:
  # 4.9 mm, 0.45 deg); a broken beam locator misses the beam or its edge by centimetres, a broken
  # volume check calls the box or the flat wall free.
  - name: short_beam
    kind: beam
    scene: {base: ../short_empty_slot.yaml, name: short_beam, appearance: {rack_random: true}}
    frames: 2
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    require: {min_detection_rate: 1, max_rms_mm: 5, max_rms_yaw_deg: 0.6}
  - name: long_beam
    kind: beam
    scene: {base: ../long_empty_slot.yaml, name: long_beam, appearance: {rack_random: true}}
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    require: {min_detection_rate: 1, max_rms_mm: 5, max_rms_yaw_deg: 0.6}
  - name: short_volume_occupied
    kind: volume
    volume_mm: [830, 400, 1200]
    scenes:
      - {base: ../short_empty_slot.yaml, name: short_box_large,
         boxes: [{name: box, frame: rack, position_mm: [-100, -103, 700], yaw_deg: 5,
                  size_mm: [500, 350, 600]}]}
      - ../short_slot_neighbour_load.yaml
    expect: occupied
    require: {min_detection_rate: 1, max_false_free: 0}
  - name: short_volume_unmeasurable
    kind: volume
    volume_mm: [830, 400, 1200]
    scene: {base: ../short_empty_slot.yaml, name: short_flat_wall,
            rack: {wall_material: {type: textureless, albedo: 0.5}}}
    expect: cannot_tell
    require: {min_detection_rate: 1, max_false_free: 0}
