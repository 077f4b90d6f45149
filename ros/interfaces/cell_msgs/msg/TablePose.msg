# A part resting flat on the table, as a task file's [x, y, yaw, placement] says it.
float64 x
float64 y
float64 yaw
# Which of the object's planar placements it rests in (as `planner placements` lists them).
uint32 placement
