# The physical radio world: interior walls as layered drywall (two 12.5 mm ITU plasterboards around the stud
# cavity, 5.5-9 dB a wall at 28 GHz, the range measured for interior drywall), furniture as 12.5 mm of ITU wood
# per face, depth 5, at the ray count where link states have converged (docs/radio.md, "Two radio worlds").
# Use it with --config physical; every other setting keeps its default.
radio:
  samples_per_src: 100000
