gravity: [0, 0, -9.81]
environment_damping: 0.2
time_step: auto
bodies:
  - {name: cloth, type: cloth, rows: 4, cols: 3, size: [1, 0.5], origin: [0, 0, 1], mass: 0.2,
     stiffness: 500, damping: 0.05, shear: {stiffness: 200, damping: 0.02}, bend: {stiffness: 50},
     pinned: [0, 2]}
