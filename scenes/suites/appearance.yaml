# Issue 15's appearance suite: every frame draws the pallet's appearance (sawn wood of random
# grain stretch, contrast 2-30 grey levels, knots, weathering, dirt, wet patches, stamps, blocks
# in side grain, end grain or chipboard; painted blue or red faces; dark plastic; a
# stretch-wrapped load) and its exposure (a window from a mean grey of about 8 to about 10%
# saturated), and a placement within the envelope. The requirements are the issue's: found in 99%
# of the frames on each side, no `found` on the negatives drawn with the same variety.
#   build/bin/pallet eval scenes/suites/appearance.yaml --out out/appearance --jobs 2
name: appearance
description: >-
  Random appearance and exposure per frame (scene key appearance: random), 200 frames per side
  over the envelope (+-25 x +-20 x +-20 mm, yaw +-3 deg) and 100 negatives.
seed: 15
groups:
  - name: short_appearance
    kind: detection
    scenes:
      - {base: ../short_nominal.yaml, name: short_appearance, appearance: random}
    expect: found
    frames: 200
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {min_detection_rate: 0.99, max_rms_mm: [1.0, 1.0, 1.5], max_worst_mm: 3,
              max_rms_yaw_deg: 0.1, min_within_2sigma: 0.9}
  - name: long_appearance
    kind: detection
    scenes:
      - {base: ../long_nominal.yaml, name: long_appearance, appearance: random}
    expect: found
    frames: 200
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {min_detection_rate: 0.99, max_rms_mm: [1.0, 1.0, 1.5], max_worst_mm: 3,
              max_rms_yaw_deg: 0.1, min_within_2sigma: 0.9}
  - name: short_appearance_negatives
    kind: detection
    side: short
    scenes:
      - {base: ../short_empty_slot.yaml, name: short_empty_appearance, appearance: random}
      - {base: ../short_fake_face.yaml, name: short_fake_appearance, appearance: random}
      - {base: ../short_boxes.yaml, name: short_boxes_appearance, appearance: random}
      - {base: ../short_wrong_side.yaml, name: short_wrong_side_appearance, appearance: random}
    expect: no_pallet
    frames: 13
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {max_false_found: 0}
  - name: long_appearance_negatives
    kind: detection
    side: long
    scenes:
      - {base: ../long_nominal.yaml, name: long_empty_appearance, appearance: random,
         pallet: {present: false}}
      - {base: ../long_nominal.yaml, name: long_fake_appearance, appearance: random,
         pallet: {fake_face: true}}
      - {base: ../long_nominal.yaml, name: long_wrong_side_appearance, appearance: random,
         pallet: {side: short}}
    expect: no_pallet
    frames: 17
    jitter_mm: [25, 20, 20]
    jitter_yaw_deg: 3
    require: {max_false_found: 0}
