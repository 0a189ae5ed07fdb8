"""Motion: the collision model (coal), collision-free transit (OMPL), per-step motion, time parameterization (ruckig) and the AR levels built on them."""
