# The cell's world: each arm, its executor's mode and its part.
builtin_interfaces/Time stamp
ArmWorld[] arms
