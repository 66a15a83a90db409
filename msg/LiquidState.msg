# Ground truth of the simulated cell's liquid (what no real sensor reports), grams.
Header header
float64 bottle         # in the bottle
float64 glass          # landed in the glass
float64 in_flight      # left the lip, not yet landed
float64 spilled
float64 rate           # g/s leaving the bottle
bool glugging
bool held              # the bottle is in the gripper
bool spout
