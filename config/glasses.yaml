# Glass table (thesis 4.2 and 4.3: the glass's properties in the database), metres and kilograms.
# The glass frame is the inside bottom centre, z up; the liquid model takes the inside as a
# cylinder of inner_radius up to the rim (height - bottom_thickness above the frame).
tumbler_390:
  description: straight 390 ml tumbler (the TAMS cell's glass)
  empty_mass: 0.21             # kg on the scale
  outer_radius: 0.037
  inner_radius: 0.034
  height: 0.115                # outer height from its foot
  bottom_thickness: 0.008
highball_400:
  description: tall 400 ml highball glass
  empty_mass: 0.30
  outer_radius: 0.0325
  inner_radius: 0.0295
  height: 0.158
  bottom_thickness: 0.012
rocks_300:
  description: wide 300 ml rocks glass with a heavy bottom
  empty_mass: 0.36
  outer_radius: 0.043
  inner_radius: 0.040
  height: 0.082
  bottom_thickness: 0.022
