# What the adaptive pour's controller believes about the liquid and the scale, and how it
# decides (tams_pour.core.pour_control.ControlParameters). rosrun tams_pour tune_pouring fits
# and rewrites it; these are the model's nominal values.
# (the liquid's density and viscosity factor come from config/liquids.yaml)
liquid:
  discharge_coefficient: 0.62
  glug_coefficient: 0.2
  inclination_gain: 1.0
  air_gap_coefficient: 1.0
scale_lag: 0.25
offset: 0.0
# s from a decision to the arm's new motion: the cycle, the limit checks of the client and of
# the driver, and the message in between (the simulated cell needs about 0.1 s)
latency: 0.25
