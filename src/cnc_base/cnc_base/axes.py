"""The two axes of the program plane, in this order everywhere: the joint
names of every setpoint and feedback message, the columns of every array."""

AXES = ("x", "y")
