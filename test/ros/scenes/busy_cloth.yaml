# A cloth whose outer steps are long (test_sigint.py): 80 x 80 nodes of 1 g, edge springs of
# 1.28e6 N/m and shear springs of 5.12e5 N/m, so dt_cr is about 2.1e-5 s: an outer step of
# 0.1 s takes about 5 300 substeps, seconds of wall time.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 0.5
time_step: auto
bodies:
  - name: cloth
    type: cloth
    rows: 80
    cols: 80
    size: [1.0, 1.0]
    origin: [0.0, 0.0, 1.0]
    node_mass: 0.001
    stiffness: 1280000
    damping: 0.0
    shear: {stiffness: 512000}
    pinned: [0, 79]
