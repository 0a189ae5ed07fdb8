"""The bottom layer: errors, the file boundary, size limits, bit arrays, the ground task, the plan validator, plan files and the action-reduction contract. Imports nothing else of the project."""
