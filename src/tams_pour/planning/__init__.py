"""Planning a pour on the human timeline: parameters, checks, Cartesian path, rotations, timing."""
