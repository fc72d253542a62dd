integrator: projective_dynamics
projective_iterations: 3
safety_factor: 0.5
max_time_step: 0.002
threads: 2
bodies:
  - {name: rope, type: rope, nodes: 5, start: [0, 0, 1], end: [1, 0, 1], mass: 0.1,
     stiffness: 100, bend: {stiffness: 10, damping: 0.1}, pinned: [0]}
