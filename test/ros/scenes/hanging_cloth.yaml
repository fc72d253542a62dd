# A small, heavily damped cloth hanging from its two top corners: at rest the pins carry exactly
# its weight, 0.1 kg * 9.81 m/s^2 = 0.981 N.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 4.0
time_step: auto
bodies:
  - name: cloth
    type: cloth
    rows: 4
    cols: 4
    size: [0.3, 0.3]
    origin: [0.0, 0.0, 1.0]
    mass: 0.1
    stiffness: 200
    damping: 0.2
    pinned: [0, 3]
