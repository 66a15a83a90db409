# One extracted human pouring motion (thesis listing 2.7, fields kept as in the thesis).
# Poses are the bottle mouth in the glass frame, stamps re-based to the motion start.
tams_pour/PoseStampedArray stampedPoses
bool bottleSpout
bool high
bool person
bool slow
bool valid
int32 initialAmount   # grams of liquid in the bottle before the pour (rounded)
int32 pouredAmount    # grams poured into the glass (rounded)

# Additions for the analysis (not in the thesis).
int32 id              # position in the extracted set
int32 configuration   # recording configuration, thesis table 5.1 (1-9, 0 = unknown)
string failure        # empty when valid, else out_of_range | not_tilted | negative_amount | repeated
string sourceBag      # recording the motion was cut from, relative to the bag folder
int32 bagIndex        # index of the motion within its recording
time startTime        # bag time of the first pose
time endTime          # bag time of the last pose
float64 initialMass   # kilograms, unrounded
float64 pouredMass    # kilograms, unrounded
float64 xLimit        # metres: the x-limit the motion was judged with; poses with x beyond it
                      # are out of the pouring area (drawn red on failed motions, fig. 7.1)
