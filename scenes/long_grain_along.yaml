# The long side of a pallet of sawn wood whose grain runs along each board: the deck and bottom
# boards (1200 mm, horizontal in the image) show long, faint streaks, the blocks their end grain.
# The case that another renderer showed the depth stage losing (issue 15).
base: long_nominal.yaml
name: long_grain_along
pallet:
  material: {type: wood, albedo: 0.55, grain_contrast: 0.05, grain_stretch: 40, pore_contrast: 0.01,
             knots_per_m2: 1, block_face: end_grain}
