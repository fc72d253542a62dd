# The ThreadSanitizer scenario's first scene (scripts/tsan.sh): a small edge-and-shear cloth, so
# that the central-difference step takes the grid fast path, on two threads (its own worker
# team). Small enough that the instrumented node keeps stepping while a client hammers it.
# tsan_cloth_rope.yaml adds a rope: the general path, with OpenMP.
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
