# A cloth dropped over a ball lying on a table: friction holds it where it lands, and
# self-contact keeps its folds from passing through each other. Units are SI.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 0.5       # 1/s
time_step: auto
contact: {self: true, thickness: 0.004, friction: 0.5}   # between the cloth's own folds
obstacles:
  - {name: table, type: plane, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], friction: 0.6}
  - {name: ball, type: sphere, center: [0.5, 0.5, 0.15], radius: 0.15, friction: 0.4}
bodies:
  - name: cloth
    type: cloth
    rows: 32
    cols: 32
    size: [0.6, 0.6]            # m: 1.9 cm between nodes, so thickness may be up to 9.7 mm
    origin: [0.2, 0.2, 0.5]
    mass: 0.15
    stiffness: 300
    damping: 0.02
    shear: {stiffness: 100, damping: 0.01}
