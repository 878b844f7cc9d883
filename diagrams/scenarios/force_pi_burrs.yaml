# Thesis §6.3-6.4 comparison, PI baseline: the same workpiece, burrs and duration as
# teleop_burrs and force_dmp_burrs; a discrete PI on Fn drives the piezo (gains from the
# plant: systems/force_pi.pi_gains_for_plant at 27 N/mm and the piezo's 21.6 Hz).
name: force_pi_burrs
description: "§6.4 baseline: PI force control over the sinusoidal workpiece with four burrs"
kind: force_pi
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
  database: ""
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
