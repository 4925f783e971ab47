"""The arm: parameters, URDF, Pinocchio model and dynamics, closed form, inverse kinematics."""
