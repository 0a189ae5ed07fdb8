"""The work cell: the scene file and its checks, global actions and the ground-action map, the detections file and the simulated localization."""
