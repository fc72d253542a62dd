# A small cloth to grasp with a tf frame, obstacles of each shape (one following the tf frame
# "probe", far from the cloth), and a rope that tears under its own weight.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 1.0
time_step: auto
obstacles:
  - {name: probe, type: sphere, center: [0.0, 0.0, 0.0], radius: 0.05, frame_id: probe}
  - {name: floor, type: plane, point: [0.0, 0.0, -5.0], normal: [0.0, 0.0, 1.0]}
  - {name: bar, type: capsule, a: [-3.0, 0.0, 0.0], b: [-3.0, 0.5, 0.0], radius: 0.02}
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
  - name: rope
    type: rope
    nodes: 3
    start: [3.0, 0.0, 1.0]
    end: [3.2, 0.0, 1.0]
    mass: 1.0
    stiffness: 10
    damping: 0.0
    tear_strain: 0.5
    pinned: [0]
