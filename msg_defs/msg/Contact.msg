# One contact between a finger and the payload, as seen by the simulator (ground truth,
# for evaluation only). Frame: header.frame_id of the ContactArray (world, REP-103).
string name                       # e.g. "left"
bool active                       # false when the contact is broken (forces are then NaN)
geometry_msgs/Point position      # contact point (m)
geometry_msgs/Vector3 normal      # unit normal, pointing from the finger into the payload
float64 normal_force              # f_n >= 0 (N)
float64 tangent_force             # |f_t| (N)
float64 friction_coefficient      # mu
float64 cone_margin               # mu f_n - |f_t| (N); > 0 strictly inside the friction cone (eq. 2.20)
