# Thesis §6.2: a participant holds 10 N with the haptic knob while the hexapod feeds the
# spindle along Y over the sinusoidal St37 workpiece (sinusoid dimensions: assumption).
name: teleop_sine
description: "§6.2 teleoperation: simulated participant p1 holds 10 N over the sinusoidal workpiece"
kind: teleop
duration_s: 40.0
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
