# Thesis §6.3-6.4 comparison, human-like controller: the force-DMP controller replays the
# best learnt reaction (fastest back to the band, §6.3) from the database that
# `deburr demos --out out/demos --db out/demos/reactions.sqlite` builds (3 simulated
# participants x 3 teleoperation runs over random burrs; path relative to the working
# directory). Same workpiece, burrs and duration as teleop_burrs and force_pi_burrs.
name: force_dmp_burrs
description: "§6.4 force-DMP controller (reactions of out/demos/reactions.sqlite) over the sinusoidal workpiece with four burrs"
kind: force_dmp
duration_s: 30.0
time_step_s: 0.001
workpiece:
  shape: sine
  length_mm: 20.0
  amplitude_um: 200.0
  wavelength_mm: 10.0
  mean_height_mm: 1.0
  grid_um: 10.0
process:
  feed_rate_mm_per_s: 0.2
  spindle_speed_rpm: 30000.0
  start_y_mm: 1.0
  gap_um: 100.0
controller:
  database: out/demos/reactions.sqlite
  participant: ""
  kp_m_per_N: 0.0
  ki_m_per_Ns: 0.0
sensor:
  noise_N: 0.02
  seed: 1
burrs:
  - {y_mm: 2.4, width_mm: 0.5, height_um: 40.0, hardness: 2.0}
  - {y_mm: 3.6, width_mm: 0.5, height_um: 70.0, hardness: 1.5}
  - {y_mm: 4.8, width_mm: 0.5, height_um: 25.0, hardness: 3.0}
  - {y_mm: 6.0, width_mm: 0.5, height_um: 55.0, hardness: 2.5}
