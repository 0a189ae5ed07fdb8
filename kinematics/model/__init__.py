"""The robot as data: the UR3e model (DH table, URDF, primitive geometry) and homogeneous transforms."""
