# Thesis §9.5: the automatic process of auto_appendix_b1 with each layer's feed picked by
# the feed-rate network (§8.4) for a desired spindle load: 17 %, the load of Table 8.1's
# 300 um pass at 0.2 mm/s and 30000 rpm (docs/assumptions.md A178). Shallower layers then
# run faster (up to 0.6 mm/s), deeper ones at 0.2 mm/s; the search, the touches and the
# cleaning pass stay at feed_rate_mm_per_s.
name: auto_appendix_b1_feed_network
description: "§9.5 automatic deburring of the Appendix B.1 profile, layer feeds from the ANN"
duration_s: 3600.0
time_step_s: 0.001
random_seed: 0
workpiece:
  shape: appendix_b1
  grid_um: 10.0
process:
  feed_rate_mm_per_s: 0.2
  spindle_speed_rpm: 30000.0
  start_y_mm: 0.5
  gap_um: 300.0
controller: !AutoDeburr
  process: layers
  depth_of_cut_um: 50.0
  feed_rate_mm_per_s: 0.2
  spindle_speed_rpm: 30000.0
  last_layer_um: 150.0
  cleaning_pass: true
  load_percent: 17.0
sensor:
  noise_N: 0.02
