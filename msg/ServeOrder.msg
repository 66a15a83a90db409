# One order of a serve: an amount of a liquid from a bottle of the rack into a glass.
string glass_frame     # tf frame of the glass (inside bottom centre, z up); '' = the cell's
string bottle          # the rack slot to take the bottle from; '' = the slot holding `liquid`
string liquid          # a liquid of config/liquids.yaml (checked against the slot's if both)
float64 amount         # g
string type            # normal | high | slow | spout
