"""The arm: one parameter set, its URDF, the Pinocchio model and its dynamics.

- ``parameters``: the frozen parameter set and the joint limits;
- ``urdf``: the URDF renderer (thin-rod links, prismatic joint, point-mass payload);
- ``model``: loading into Pinocchio, payload variants by inertia arithmetic;
- ``dynamics``: CRBA, RNEA, ABA, Coriolis, gravity, Jacobians, joint wrenches, one state;
- ``parallel``: RNEA, ABA and gravity on batches of states (3, n), one model per payload;
- ``closed_form``: the report's closed-form H, C, G, J (section 1b) in numpy;
- ``kinematics``: closed-form inverse kinematics and joint-limit checks.
"""
