integrator: rk4
frame_id: map
bodies:
  - name: tri
    type: custom
    nodes: [[0, 0, 0, 1], [1, 0, 0, 1], [0, 1, 0, 0.5]]
    springs: [[0, 1, 10, 0.1], [1, 2, 10, 0], [2, 0, 5, 0, 0.8]]
    triangles: [[0, 1, 2]]
    velocities: [[0, 0, 0], [0, 0, 1], [0, 0, -1]]
    pinned: [0]
  - {name: r2, type: rope, nodes: 2, node_mass: 1, stiffness: 1}
