# The radio world calibrated to WAN's Wireless InSite: every extruded edge, furniture included, is WAN's layered
# drywall (εr 2.94, σ 0.1226 S/m at 28 GHz), tracing depth 6 lets a path cross three walls, at the ray count
# where link states have converged. The wall faces' thickness is fitted to WAN's Bowlus labels (transmitter 3):
# at 0.2 m a face and 100,000 rays, 94.2 % of receivers are in WAN's class, 0.93 of WAN's outage and its outage
# share are met; 44 % of WAN's higher-order receivers go silent (thinner faces keep them and lose WAN's outage:
# docs/radio.md, "Two radio worlds"). The rays leave within 2 degrees of the horizontal, where every path between
# antennas at one height runs: 25,000 of them change fewer than 0.8 % of link states on doubling, and fewer with
# the solver's seed than 100,000 over the whole sphere (docs/radio.md, "Convergence").
# It is piprl's default radio (RadioConfig()), chosen by its fidelity to WAN's labels: docs/radio.md, "Two radio
# worlds". --config wan names it; every other setting keeps its default.
radio:
  wall_material: wan_drywall
  furniture_material: wan_drywall
  wall_thickness_m: 0.2
  max_depth: 6
  samples_per_src: 25000
  ray_elevation_deg: 2.0
# Full mode's link-state classifier, trained on this world's radio maps of A-O (`piprl radio classifier --train
# --config wan`; docs/radio.md, "Two radio worlds"): the shipped one by name, wan_classifier.pt here.
classifier: wan
