# The paper's first example: a cloth of quad cells with springs along the cell edges (Fig. 1),
# hanging from two pinned corners. Units are SI. Every key is optional unless marked required.
frame_id: world                 # tf frame the positions are given in
gravity: [0.0, 0.0, -9.81]      # m/s^2
environment_damping: 0.2        # c in C = c*M (paper Eq. 3), 1/s; 0 = no damping pass
integrator: central_difference  # the paper's explicit scheme (Eqs. 4-11)
time_step: auto                 # s, or auto = safety_factor * critical time step (Eq. 9)
safety_factor: 0.9              # fraction of the critical time step used by auto, in [0.001, 1]
max_time_step: 0.001            # s, cap of auto when no spring limits the step
bodies:
  - name: cloth                 # required, unique; used by services and in marker namespaces
    type: cloth                 # required: cloth, cube, rope, custom or mesh
    rows: 20                    # required: node rows (along y), >= 2
    cols: 20                    # required: node columns (along x), >= 2; node (r, c) = r*cols + c
    size: [1.0, 1.0]            # m, extent along x (columns) and y (rows)
    origin: [0.0, 0.0, 1.0]     # m, position of node 0; the cloth lies in the x-y plane
    mass: 0.2                   # kg, total, spread evenly (or node_mass: kg each)
    stiffness: 500              # N/m, edge springs (required)
    damping: 0.05               # N*s/m, along each edge spring (paper Eq. 2)
    shear: {stiffness: 200, damping: 0.02}   # optional: both diagonals of every cell
    # bend: {stiffness: 50}     # optional: springs to the node two away
    pinned: [0, 19]             # local node indices held in place
