# The cloth of hanging_cloth.yaml, unpinned, lying flat 1 mm above a table with friction: at rest
# the table carries exactly its weight, 0.1 kg * 9.81 m/s^2 = 0.981 N (~reaction/cloth/table).
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 4.0
time_step: auto
obstacles:
  - {name: table, type: plane, point: [0.0, 0.0, 0.0], normal: [0.0, 0.0, 1.0], friction: 0.4}
bodies:
  - name: cloth
    type: cloth
    rows: 4
    cols: 4
    size: [0.3, 0.3]
    origin: [0.0, 0.0, 0.001]
    mass: 0.1
    stiffness: 200
    damping: 0.2
