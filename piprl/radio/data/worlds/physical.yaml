# The physical radio world: interior walls as layered drywall (two 12.5 mm ITU plasterboards around the stud
# cavity, 5.5-9 dB a wall at 28 GHz, the range measured for interior drywall), furniture as 12.5 mm of ITU wood
# per face, depth 5, at the ray count where link states have converged (docs/radio.md, "Two radio worlds").
# The rays leave within 2 degrees of the horizontal: between antennas at one height every path is horizontal,
# and 25,000 rays in that band change fewer than 0.4 % of link states with the solver's seed or on doubling
# (docs/radio.md, "Convergence").
# Use it with --config physical; every other setting keeps its default (the wan world's radio is the default:
# these lines say every radio setting that differs from it).
radio:
  wall_material: plasterboard
  furniture_material: wood
  wall_thickness_m: 0.0125
  max_depth: 5
  samples_per_src: 25000
  ray_elevation_deg: 2.0
# Full mode's link-state classifier, trained on this world's radio maps of A-O (`piprl radio classifier --train
# --config physical`; docs/radio.md, "Two radio worlds"): the shipped one by name, physical_classifier.pt here.
classifier: physical
