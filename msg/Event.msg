# One thing that happened to the simulation (published on ~events): enough to replay a session.
std_msgs/Header header
# Commands (a replay applies them at `step`): pin, unpin, grab, release, cut, reset,
#   set_integrator, obstacle_pose, spring_scale, environment_damping, safety_factor,
#   attach (a grab at `targets`), detach (a release), load_scene, load_state.
# Outcomes (a replay checks that it produces them too): instability, tear.
# Node-level (not applied): pause, resume, step, save_state, replay.
string what
string body                      # the body (spring_scale: the body; obstacle_pose: the obstacle)
int32[] nodes                    # local node indices in `body`
geometry_msgs/Point[] targets    # pin positions or grab targets, one per node; empty when unused
float64[] values                 # spring_scale: [stiffness_scale, damping_scale];
                                 # environment_damping: [c 1/s]; safety_factor: [factor];
                                 # obstacle_pose: the 3 x 4 matrix [R | t] row by row (exact)
string detail                    # set_integrator: the name; load_scene, load_state: the path;
                                 # attach: the tf frame; tear: "springs=..."; otherwise for people
int64 step                       # world step index when it was applied
float64 sim_time                 # world simulated time when it was applied [s]
uint64 state_hash                # the world's state hash right after it (World::state_hash)
