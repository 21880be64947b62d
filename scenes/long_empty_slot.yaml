# Negative of the long side, and the rack's beam for `pallet rack`: the slot is empty (rack,
# beams, wall and both neighbours, no pallet). `locate --side long` must report "no pallet";
# `rack --expect-mm 0,72,1400` finds the front beam's top front edge.
base: long_nominal.yaml
name: long_empty_slot
pallet: {present: false, side: long}
