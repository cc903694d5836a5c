# The quick radio world: the physical world's materials (each wall face one 12.5 mm ITU plasterboard, furniture
# 12.5 mm of ITU wood a face) at depth 5 and 3,000 rays over the whole sphere. It has not converged: at 3,000 rays
# 5 % of Bowlus's receivers fall in outage where 100,000 rays find a path (docs/radio.md, "Convergence"). It
# traces a map in seconds, not minutes, with a third of the memory, so the tests and quick looks use it; it was
# piprl's default radio before the wan world (results/reproduce_quick ran in it).
# Use it with --config quick; every other setting keeps its default.
radio:
  wall_material: plasterboard
  furniture_material: wood
  wall_thickness_m: 0.0125
  max_depth: 5
  samples_per_src: 3000
  ray_elevation_deg: 90.0
# Full mode's link-state classifier, trained on this world's radio maps of A-O: the shipped one by name,
# quick_classifier.pt here.
classifier: quick
