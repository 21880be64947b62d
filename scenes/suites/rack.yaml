# Issue 18's suite: the rack's front beam and the free-volume check, on rendered slots over the
# envelope (the rack, with whatever stands in it, moved by +-30 x +-20 x +-30 mm, yawed +-2 deg
# and rolled +-0.5 deg) with the rack's look drawn per frame (appearance rack_random: the beams'
# paint and depth, the back wall's concrete, the boxes' materials, each light at 0.1-2 times).
# The requirements are the issue's: the beam's edge height and depth RMS at most 1.5 mm, yaw RMS
# at most 0.2 deg, 90-99% within 2 sigma; no `free` on the occupied slots (anything of 50 mm or
# more in the volume), at least 98% `free` on the empty ones, `cannot_tell` on slots that cannot
# be measured.
#   build/bin/pallet eval scenes/suites/rack.yaml --out out/rack --jobs 2
name: rack
description: >-
  The front beam (120 frames), the volume check on 209 occupied and 200 empty slots and on 12
  that cannot be measured, both sides, the rack's look and pose drawn per frame.
seed: 18
groups:
  - name: short_beam
    kind: beam
    scenes:
      - {base: ../short_empty_slot.yaml, name: short_beam, appearance: {rack_random: true}}
    frames: 60
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: found
    require: {min_detection_rate: 0.95, max_rms_mm: 1.5, max_rms_yaw_deg: 0.2,
              min_within_2sigma: 0.9}
  - name: long_beam
    kind: beam
    scenes:
      - {base: ../long_empty_slot.yaml, name: long_beam, appearance: {rack_random: true}}
    frames: 60
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: found
    require: {min_detection_rate: 0.95, max_rms_mm: 1.5, max_rms_yaw_deg: 0.2,
              min_within_2sigma: 0.9}
  # A box of 830 x 400 x 1200 mm on the short side's beam (a pallet put down short side first).
  # Occupants in the rack's frame: x along the beam, y down (the beam's top at 72 mm), z into the
  # rack from the slot's face plane (the volume's front).
  - name: short_volume_occupied
    kind: volume
    volume_mm: [830, 400, 1200]
    scenes:
      - {base: ../short_empty_slot.yaml, name: short_cube_near, appearance: {rack_random: true},
         boxes: [{name: cube, frame: rack, position_mm: [150, 47, 75], size_mm: [50, 50, 50]}]}
      - {base: ../short_empty_slot.yaml, name: short_cube_middle, appearance: {rack_random: true},
         boxes: [{name: cube, frame: rack, position_mm: [-250, 47, 600], yaw_deg: 30,
                  size_mm: [50, 50, 50]}]}
      - {base: ../short_empty_slot.yaml, name: short_cube_far, appearance: {rack_random: true},
         boxes: [{name: cube, frame: rack, position_mm: [300, 47, 1050], size_mm: [50, 50, 50]}]}
      - {base: ../short_empty_slot.yaml, name: short_box_small, appearance: {rack_random: true},
         boxes: [{name: box, frame: rack, position_mm: [0, -53, 500], size_mm: [300, 250, 400]}]}
      - {base: ../short_empty_slot.yaml, name: short_box_large, appearance: {rack_random: true},
         boxes: [{name: box, frame: rack, position_mm: [-100, -103, 700], yaw_deg: 5,
                  size_mm: [500, 350, 600]}]}
      - {base: ../short_empty_slot.yaml, name: short_board_along,
         appearance: {rack_random: true},
         boxes: [{name: board, frame: rack, position_mm: [-200, 61, 600],
                  size_mm: [100, 22, 900]}]}
      - {base: ../short_empty_slot.yaml, name: short_board_across,
         appearance: {rack_random: true},
         boxes: [{name: board, frame: rack, position_mm: [0, 61, 300], size_mm: [700, 22, 100]}]}
      - {base: ../short_empty_slot.yaml, name: short_strap, appearance: {rack_random: true},
         boxes: [{name: strap, frame: rack, position_mm: [100, -253, 400], yaw_deg: 8,
                  size_mm: [50, 350, 3]}]}
      - {base: ../short_nominal.yaml, name: short_pallet_in_slot,
         appearance: {random: true, rack_random: true}}
      - {base: ../short_empty_slot.yaml, name: short_load_left, appearance: {rack_random: true},
         boxes: [{name: load, frame: rack, position_mm: [-595, -228, 600],
                  size_mm: [600, 600, 1100]}]}
      - {base: ../short_empty_slot.yaml, name: short_load_right, appearance: {rack_random: true},
         boxes: [{name: load, frame: rack, position_mm: [635, -228, 600],
                  size_mm: [600, 600, 1100]}]}
    frames: 10
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: occupied
    require: {max_false_free: 0}
  # A box of 1240 x 400 x 800 mm on the long side's beam.
  - name: long_volume_occupied
    kind: volume
    volume_mm: [1240, 400, 800]
    scenes:
      - {base: ../long_empty_slot.yaml, name: long_cube_near, appearance: {rack_random: true},
         boxes: [{name: cube, frame: rack, position_mm: [200, 47, 75], size_mm: [50, 50, 50]}]}
      - {base: ../long_empty_slot.yaml, name: long_cube_middle, appearance: {rack_random: true},
         boxes: [{name: cube, frame: rack, position_mm: [-400, 47, 400], yaw_deg: 30,
                  size_mm: [50, 50, 50]}]}
      - {base: ../long_empty_slot.yaml, name: long_cube_far, appearance: {rack_random: true},
         boxes: [{name: cube, frame: rack, position_mm: [450, 47, 700], size_mm: [50, 50, 50]}]}
      - {base: ../long_empty_slot.yaml, name: long_box_small, appearance: {rack_random: true},
         boxes: [{name: box, frame: rack, position_mm: [0, -53, 400], size_mm: [300, 250, 300]}]}
      - {base: ../long_empty_slot.yaml, name: long_box_large, appearance: {rack_random: true},
         boxes: [{name: box, frame: rack, position_mm: [-200, -103, 450], yaw_deg: 5,
                  size_mm: [600, 350, 500]}]}
      - {base: ../long_empty_slot.yaml, name: long_board_along, appearance: {rack_random: true},
         boxes: [{name: board, frame: rack, position_mm: [-300, 61, 400],
                  size_mm: [100, 22, 650]}]}
      - {base: ../long_empty_slot.yaml, name: long_board_across, appearance: {rack_random: true},
         boxes: [{name: board, frame: rack, position_mm: [0, 61, 300], size_mm: [1000, 22, 100]}]}
      - {base: ../long_empty_slot.yaml, name: long_strap, appearance: {rack_random: true},
         boxes: [{name: strap, frame: rack, position_mm: [200, -253, 400], yaw_deg: 8,
                  size_mm: [50, 350, 3]}]}
      - {base: ../long_nominal.yaml, name: long_pallet_in_slot,
         appearance: {random: true, rack_random: true}}
      - {base: ../long_empty_slot.yaml, name: long_load_left, appearance: {rack_random: true},
         boxes: [{name: load, frame: rack, position_mm: [-800, -228, 400],
                  size_mm: [600, 600, 700]}]}
      - {base: ../long_empty_slot.yaml, name: long_load_right, appearance: {rack_random: true},
         boxes: [{name: load, frame: rack, position_mm: [840, -228, 400],
                  size_mm: [600, 600, 700]}]}
    frames: 9
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: occupied
    require: {max_false_free: 0}
  # Empty slots whose back shows texture (concrete, or the next pallet in the row behind).
  - name: short_volume_empty
    kind: volume
    volume_mm: [830, 400, 1200]
    scenes:
      - {base: ../short_empty_slot.yaml, name: short_empty_wall_near,
         appearance: {rack_random: true, any_wall_share: 0}}
      - {base: ../short_empty_slot.yaml, name: short_empty_wall_far,
         appearance: {rack_random: true, any_wall_share: 0},
         rack: {back_distance_mm: 2400}}
      - {base: ../short_empty_slot.yaml, name: short_empty_wall_very_far,
         appearance: {rack_random: true, any_wall_share: 0},
         rack: {back_distance_mm: 3200}}
      - {base: ../short_empty_slot.yaml, name: short_empty_pallet_behind,
         appearance: {rack_random: true, any_wall_share: 0},
         rack: {back: pallet, back_distance_mm: 2000}}
    frames: 25
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: free
    require: {min_detection_rate: 0.98}
  - name: long_volume_empty
    kind: volume
    volume_mm: [1240, 400, 800]
    scenes:
      - {base: ../long_empty_slot.yaml, name: long_empty_wall_near,
         appearance: {rack_random: true, any_wall_share: 0}}
      - {base: ../long_empty_slot.yaml, name: long_empty_wall_far,
         appearance: {rack_random: true, any_wall_share: 0},
         rack: {back_distance_mm: 2400}}
      - {base: ../long_empty_slot.yaml, name: long_empty_wall_very_far,
         appearance: {rack_random: true, any_wall_share: 0},
         rack: {back_distance_mm: 3200}}
      - {base: ../long_empty_slot.yaml, name: long_empty_pallet_behind,
         appearance: {rack_random: true, any_wall_share: 0},
         rack: {back: pallet, back_distance_mm: 2000}}
    frames: 25
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: free
    require: {min_detection_rate: 0.98}
  # Slots the camera cannot measure: a back wall of flat paint, and a slot lit by a faint lamp
  # alone. Never free; cannot_tell with the reason.
  - name: short_volume_unmeasurable
    kind: volume
    empty: true  # (dark or flat, but empty: free at a hint's exposure is no false free)
    volume_mm: [830, 400, 1200]
    scenes:
      - {base: ../short_empty_slot.yaml, name: short_flat_wall,
         rack: {wall_material: {type: textureless, albedo: 0.5}}}
      - {base: ../short_empty_slot.yaml, name: short_dark_slot,
         lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 150}], ambient: 5}
    frames: 3
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: cannot_tell
    require: {min_detection_rate: 1, max_false_free: 0}
  - name: long_volume_unmeasurable
    kind: volume
    empty: true  # (dark or flat, but empty: free at a hint's exposure is no false free)
    volume_mm: [1240, 400, 800]
    scenes:
      - {base: ../long_empty_slot.yaml, name: long_flat_wall,
         rack: {wall_material: {type: textureless, albedo: 0.5}}}
      - {base: ../long_empty_slot.yaml, name: long_dark_slot,
         lights: [{name: truck_lamp, position_mm: [250, -150, 0], intensity: 300}], ambient: 5}
    frames: 3
    jitter_mm: [30, 20, 30]
    jitter_yaw_deg: 2
    jitter_roll_deg: 0.5
    expect: cannot_tell
    require: {min_detection_rate: 1, max_false_free: 0}
