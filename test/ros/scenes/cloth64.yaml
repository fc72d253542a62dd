# A 64 x 64 cloth hanging from its two top corners (the haptic test's scene, haptic.test):
# 16 002 springs, edges and shear, central difference at the automatic step.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 1.0
time_step: auto
bodies:
  - name: cloth
    type: cloth
    rows: 64
    cols: 64
    size: [1.0, 1.0]
    origin: [0.0, 0.0, 1.0]
    mass: 0.2
    stiffness: 500
    damping: 0.05
    shear: {stiffness: 500, damping: 0.05}
    pinned: [0, 63]
