# One arm of the cell and its part, as the arm's executor reports them.
string arm
# The executor's mode: idle, executing, holding, stopped, fault.
string mode
# The plan the arm runs, 0 when none.
uint64 plan_id
# The arm's part as the task that placed it named it (a built-in object or a mesh path);
# empty when no task has placed one yet.
string part_object
float64 part_scale
# absent, resting, moving or held.
string part_status
# Where the part is, in the cell's world frame (m).
geometry_msgs/Pose part_pose
# The gripper's jaw opening (m).
float64 gripper_opening
