# Liquid table (thesis 4.2: the liquid's properties), at 20 degrees C.
# density in kg/m^3; viscosity (dynamic) in mPa s, for the record; viscosity_factor is what the
# liquid model multiplies the discharge over the lip with (1: water; below 1: the slower
# outflow of a more viscous liquid through a 2 cm mouth, an estimate until tune_pouring fits
# the discharge of the liquid in hand).
water:
  density: 998.0
  viscosity: 1.0
  viscosity_factor: 1.0
orange_juice:
  density: 1045.0
  viscosity: 1.6
  viscosity_factor: 0.97
milk:
  density: 1032.0
  viscosity: 2.1
  viscosity_factor: 0.95
olive_oil:
  density: 911.0
  viscosity: 84.0
  viscosity_factor: 0.7
simple_syrup:                # a bar's 1:1 sugar syrup
  density: 1230.0
  viscosity: 15.0
  viscosity_factor: 0.82     # between milk's and olive oil's, on the log of the viscosity
