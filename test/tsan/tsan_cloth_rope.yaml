# The ThreadSanitizer scenario's second scene (scripts/tsan.sh; the client's ~load_scene alternates
# between the two): the cloth of tsan_cloth.yaml and a rope. A spring off the cloth's grid turns
# the grid fast path off, so central difference takes the general path, whose force pass runs in
# OpenMP on the two threads.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 0.5
time_step: auto
threads: 2
bodies:
  - name: cloth
    type: cloth
    rows: 12
    cols: 12
    size: [0.4, 0.4]
    origin: [0.0, 0.0, 1.0]
    mass: 0.2
    stiffness: 300
    damping: 0.05
    shear: {stiffness: 100}
    pinned: [0, 11]
  - name: rope
    type: rope
    nodes: 10
    start: [0.6, 0.0, 1.2]
    end: [0.6, 0.0, 0.7]
    node_mass: 0.02
    stiffness: 200
    damping: 0.05
    pinned: [0]
