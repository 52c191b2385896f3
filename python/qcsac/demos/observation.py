"""Where each quantity sits in the 98-float observation (docs/benchmark.md, observation)."""

SIDE_SLIP = 0
"""Side slip β [rad]."""
V_LONG = 1
"""Longitudinal velocity [m/s]."""
A_LONG = 2
"""Longitudinal acceleration [m/s²]."""
A_LAT = 3
"""Lateral acceleration [m/s²]."""
CROSS_TRACK = 4
"""Cross-track error from the starting lane's centre line, left positive [m]."""
HEADING = 5
"""Heading error to that line [rad]."""
YAW_RATE = 6
"""Yaw rate [rad/s]."""
STEER_WHEEL_ANGLE = 7
"""Steering-wheel angle [rad]."""
RAYS = 8
"""First of the ray distances [m]."""
