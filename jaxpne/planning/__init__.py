"""The planner: task -> action reduction (the one layer that meets ``kinematics``) -> search -> plan shortening -> validated plan; closed-loop execution."""
