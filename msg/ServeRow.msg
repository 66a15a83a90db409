# What became of one order of a serve.
int32 order            # its index in the goal's orders
string slot            # the slot its bottle came from ('' refused before one was chosen)
string liquid
string status          # served | missed | failed | refused | canceled | not reached
float64 amount         # g asked
float64 poured         # g, by `poured_by`
float64 spilled        # g
float64 error          # g, poured - amount (NaN: not poured)
string poured_by       # scale | wrist | ''
float64 fill           # g in the bottle after the pick, by the wrist sensor
float64 duration       # s from the order's start to the bottle back in its slot
string reason          # what happened, or why not
