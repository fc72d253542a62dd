# One command applied to the simulation (published on ~events): enough to replay a session.
std_msgs/Header header
# pin, unpin, grab, release, cut, reset, pause, resume, step, load_scene, set_integrator, tune
# (detail: the new values, e.g. "stiffness_scale=4 damping_scale=1"), attach, detach, tear,
# instability
string what
string body
int32[] nodes                    # local node indices in `body`
geometry_msgs/Point[] targets    # pin positions or the grab target; empty when not used
string detail                    # e.g. "springs_removed=4", a scene path, a step count
int64 step                       # world step index when it was applied
float64 sim_time                 # world simulated time when it was applied [s]
