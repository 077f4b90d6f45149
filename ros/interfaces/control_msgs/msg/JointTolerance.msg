# How far one joint may be from where its trajectory says (0: the controller's default,
# negative: no limit). Written for the cell from control_msgs' field list (Kilted, 6.x).
string name
float64 position
float64 velocity
float64 acceleration
