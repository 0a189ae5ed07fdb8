"""Inverse kinematics: one batched pytorch-kinematics solve for all global actions (cached), the closed-form UR oracle, grasp options and the feasibility report."""
