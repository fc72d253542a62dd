integrator: velocity_verlet
gravity: [0, -1.62, 0]
bodies:
  - {name: a, type: cloth, rows: 2, cols: 2, mass: 1, stiffness: 10}
  - {name: b, type: cube, cells: [1, 1, 1], mass: 1, stiffness: 10, origin: [2, 0, 0]}
integrator: symplectic_euler
