image: willow_wing.pgm
mode: trinary
resolution: 0.05
origin:
- 8.0
- 0.5
- 0.0
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
