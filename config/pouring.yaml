# What the adaptive pour's controller believes and how it decides (tams_pour.control.controller.ControlParameters),
# written by rosrun tams_pour tune_pouring (run it again, or edit by hand); this one on the simulated cell, nominal plant.
# tune_pouring: fitted from 4 pours on the glass scale (17 model replays); scale residual 0.36 g -> 0.22 g rms
#   discharge_coefficient: 0.62 -> 0.6221
#   glug_coefficient: 0.2 -> 0.2
#   scale_lag (s): 0.25 -> 0.2498
#   bottle_empty_mass (kg): the bottle table -> 0.1276
#   flow_spread: 0.3 -> 0.05
# flow factors left per pour: 0.997, 1.017, 0.999, 0.997
# the liquid's density and viscosity factor come from config/liquids.yaml
liquid:
  discharge_coefficient: 0.6220683228797171
  glug_coefficient: 0.20001980914474246
  inclination_gain: 1.0
  air_gap_coefficient: 1.0
scale_lag: 0.24978531881809793
scale_noise: 6.0e-05
tare_spread: 5.0e-05
flow_spread: 0.05
flow_drift: 0.05
k_min: 0.3
k_max: 3.0
latency: 0.25
cycle: 0.02
prediction_step: 0.01
offset: 0.0
bottle_empty_mass: 0.12760895148693002
tuned_for: water_075/water
