# A rope whose fixed time step is about 3x its critical step: node mass 0.01 kg, k = 100 N/m,
# omega_max ~ 2 sqrt(k/m) = 200 rad/s, so dt_cr ~ 2 / omega_max = 0.01 s; time_step 0.03 s.
frame_id: world
environment_damping: 0.0
time_step: 0.03
bodies:
  - name: rope
    type: rope
    nodes: 11
    start: [0.0, 0.0, 1.0]
    end: [1.0, 0.0, 1.0]
    node_mass: 0.01
    stiffness: 100
    damping: 0.0
    pinned: [0]
