# What the adaptive pour's controller believes about the liquid and the scale, and how it
# decides (tams_pour.core.pour_control.ControlParameters). rosrun tams_pour tune_pouring fits
# and rewrites it; these are the model's nominal values.
liquid:
  density: 1000.0
  discharge_coefficient: 0.62
  viscosity_factor: 1.0
  glug_coefficient: 0.2
  inclination_gain: 1.0
  air_gap_coefficient: 1.0
scale_lag: 0.25
offset: 0.0
# s from a decision to the arm's new motion: the cycle, the limit checks of the client and of
# the driver, and the message in between (the simulated cell needs 0.1-0.2 s; more under load)
latency: 0.3
