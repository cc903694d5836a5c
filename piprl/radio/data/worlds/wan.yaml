# The radio world calibrated to WAN's Wireless InSite: every extruded edge, furniture included, is WAN's layered
# drywall (εr 2.94, σ 0.1226 S/m at 28 GHz), tracing depth 6 lets a path cross three walls, at the ray count where
# link states have converged; the board thickness is fitted to WAN's Bowlus labels and SNRs (docs/radio.md,
# "Two radio worlds"). Use it with --config wan; every other setting keeps its default.
radio:
  wall_material: wan_drywall
  furniture_material: wan_drywall
  max_depth: 6
  samples_per_src: 100000
