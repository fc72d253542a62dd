# Snapshot of a running simulation, published on ~state after a step (made to be recorded with
# rosbag). Arrays over nodes are flat: node n of body b is index body_first_node[b] + n.
# header.stamp is the ROS time of the snapshot (the simulated clock when ~publish_clock is on);
# header.seq counts publications without gaps; header.frame_id is the frame of every position.
std_msgs/Header header

string[] body_names
uint32[] body_first_node       # offset of each body's node 0 in the node arrays
uint32[] body_node_count       # nodes of each body

geometry_msgs/Point[] positions     # [m], one per node
geometry_msgs/Vector3[] velocities  # [m/s], one per node
bool[] pinned                       # held at a pin target
bool[] grabbed                      # follows a grab target (prescribed displacement)
bool[] alive                        # false once cut off

float64 kinetic_energy      # [J]
float64 potential_energy    # [J] elastic + gravitational
float64 elastic_energy      # [J]
float64 max_strain          # max |l - l0| / l0 over live springs
uint32 live_nodes
uint32 live_springs

float64 sim_time            # simulated time of the world [s] (back to 0 on reset / load_scene)
int64 step                  # steps of the world since its start
float64 time_step           # integrator step dt [s]
float64 critical_time_step  # dt_cr [s]; +inf when no spring limits the step
int32 substeps              # integrator steps per outer step
float64 outer_step          # simulated time per loop iteration [s]
float64 real_time_factor    # measured simulated / wall time over the last second
bool paused
uint32 instability_events
uint64 state_hash          # FNV-1a hash of the world state bits: equal hashes, identical sessions
