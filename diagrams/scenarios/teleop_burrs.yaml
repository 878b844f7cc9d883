# Thesis §6.2-6.3 comparison, human: participant p1 holds 10 N with the haptic knob over
# the same workpiece, burrs and duration as force_dmp_burrs and force_pi_burrs. (The
# demonstrations of `deburr demos` use other, seeded random burrs on the same workpiece.)
name: teleop_burrs
description: "§6.3 comparison, human: participant p1 holds 10 N over the sinusoidal workpiece with four burrs"
kind: teleop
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
operator:
  participant: p1
  seed: 0
sensor:
  noise_N: 0.02
  seed: 1
burrs:
  - {y_mm: 2.4, width_mm: 0.5, height_um: 40.0, hardness: 2.0}
  - {y_mm: 3.6, width_mm: 0.5, height_um: 70.0, hardness: 1.5}
  - {y_mm: 4.8, width_mm: 0.5, height_um: 25.0, hardness: 3.0}
  - {y_mm: 6.0, width_mm: 0.5, height_um: 55.0, hardness: 2.5}
