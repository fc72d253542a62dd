integrator: implicit_euler
time_step: 0.001
bodies:
  - name: cube
    type: cube
    cells: [2, 1, 2]
    size: [0.2, 0.1, 0.2]
    node_mass: 0.01
    stiffness: 1000
    damping: 0.1
    face_diagonals: {stiffness: 400}
    space_diagonals: false
    velocity: [0, 0, 1]
