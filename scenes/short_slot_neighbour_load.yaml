# Drop-off: the left neighbour's load (a stretch-wrapped box) reaches 120 mm into the empty slot;
# `pallet check-volume --volume-mm 830,400,1200 --above-beam` must say occupied, and where.
base: short_empty_slot.yaml
name: short_slot_neighbour_load
boxes:
  - {name: load, frame: rack, position_mm: [-595, -228, 600], size_mm: [600, 600, 1100],
     material: stretch_wrap}
