# Live tuning (test_tuning.py). No gravity, no damping at all, so that:
# - the cloth, 36 nodes of 0.01 kg with k = 16 000 N/m, sets the critical time step alone
#   (omega_max^2 ~ k / m: the rope's 10 / 0.5 is 80 000 times smaller), and xi = 0, so that
#   dt_cr = 2 / omega_max exactly (about 0.8 ms, below max_time_step) and stiffness_scale s
#   gives dt_cr / sqrt(s);
# - the cloth translates rigidly at 1 m/s (springs at rest length): with environmental damping c
#   its velocity decays as v(t) = v0 exp(-c t), the rope stays still.
frame_id: world
gravity: [0.0, 0.0, 0.0]
environment_damping: 0.0
time_step: auto
bodies:
  - name: cloth
    type: cloth
    rows: 6
    cols: 6
    size: [0.5, 0.5]
    origin: [0.0, 0.0, 1.0]
    node_mass: 0.01
    stiffness: 16000
    damping: 0.0
    velocity: [1.0, 0.0, 0.0]
  - name: rope
    type: rope
    nodes: 3
    start: [0.0, 3.0, 1.0]
    end: [0.4, 3.0, 1.0]
    node_mass: 0.5
    stiffness: 10
    damping: 0.0
