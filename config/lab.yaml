# The simulated pouring lab (thesis chapter 5): motion-capture cage, table, glass, scale and
# the people who pour. Metres, radians, kilograms, seconds.
frames: {world: world, table: table_top, glass: glass}
world_to_table: {xyz: [0.82, 0.47, 0.74], rpy: [0, 0, 0.31]}
# The glass stands on an upside-down cup (thesis 5.2); its frame at the inside bottom centre.
table_to_glass: {xyz: [0.12, -0.05, 0.085], rpy: [0, 0, 0.0]}
# The scale's weighing plate, in the glass frame: beside the glass, inside the pouring area
# (x below the extractor's x-limit of 0.20 m, y beyond its y-toggle of 0.18 m).
scale_in_glass: [-0.02, 0.30, -0.055]
bottle: water_075          # from config/bottles.yaml
# The glass is the cell's (config/cell.yaml: radii, height, the three pour markers).

topics: {pose: /bottle/pose, weight: /scale/weight}
pose_rate: 240.0
weight_rate: 10.0
scale:
  resolution: 0.001
  bias: 0.0012             # +- per recording (with the 1 g steps: the +-2 g of 7.3.3)
  noise: 0.0003
  settle_time: 0.35        # bounce after putting the bottle down
motion_capture_noise: 0.00005
# The markers' case on the bottle: where the mocap rigid body's origin is. The mouth in the
# body frame (what `calibrate mouth` measures; only the live lab, simulate_lab --live, uses it).
body_to_mouth: {xyz: [0.012, -0.008, 0.142], rpy: [0.04, -0.03, 0.6]}

fill: [0.62, 0.70]         # liquid mass after a refill, kg
empty_below: 0.012         # a bottle with less than this is refilled
rest: [3.0, 7.0]           # s on the scale between pours (the glass is poured back)

# Configurations are thesis table 5.1 (tams_pour.motion.recording.CONFIGURATIONS).
# The default data set: 13 recordings like the thesis', cycling through the people.
recordings:
  configurations: [1, 2, 3, 4, 5, 6, 7, 8, 9, 1, 2, 3, 8]
  bottles: [2, 2, 3, 2, 3, 3, 1, 2, 2, 1, 2, 2, 2]

people:
  - {name: anna,  tremor: 0.0006, tremor_hz: 9.5,  drift: 0.0020, speed: 1.00, height: 0.035, side: 0.10}
  - {name: ben,   tremor: 0.0009, tremor_hz: 11.0, drift: 0.0030, speed: 1.15, height: 0.028, side: -0.15}
  - {name: chloe, tremor: 0.0004, tremor_hz: 8.5,  drift: 0.0015, speed: 0.90, height: 0.045, side: 0.25}
  - {name: david, tremor: 0.0007, tremor_hz: 10.0, drift: 0.0025, speed: 1.05, height: 0.038, side: -0.05}

# Chance per pour of each failure the thesis met (7.1.1); labelled in the ground truth.
failures:
  spill: 0.075             # spilled, bottle taken out past the x-limit (out_of_range)
  aborted: 0.012           # not tilted enough (not_tilted)
  scale_bump: 0.022        # hand on the scale when putting down (negative_amount)
  repeated: 0.008          # two pours without putting the bottle down (repeated)
  unusual: 0.01            # valid, but with a far detour first (fig. 7.4)
