# Drop-off: an otherwise empty slot with a 50 mm cardboard cube on the front beam's top, 150 mm
# right of the slot's centre: the smallest thing `pallet check-volume` must not call free
# (`--volume-mm 830,400,1200 --above-beam`).
base: short_empty_slot.yaml
name: short_slot_cube
boxes:
  - {name: cube, frame: rack, position_mm: [150, 47, 75], size_mm: [50, 50, 50], material: cardboard}
