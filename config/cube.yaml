# The paper's second example: a cube built of cell-cubes with springs along the edges, the face
# diagonals and the space diagonals (Fig. 2), free to move as a rigid body. Without gravity it
# floats where it is; drag a node in rviz and the whole body follows, turns and deforms.
frame_id: world                 # tf frame the positions are given in
gravity: [0.0, 0.0, 0.0]        # m/s^2: off, so the free cube stays in view
environment_damping: 0.5        # c in C = c*M (paper Eq. 3), 1/s
integrator: central_difference  # the paper's explicit scheme (Eqs. 4-11)
time_step: auto                 # s, or auto = safety_factor * critical time step (Eq. 9)
safety_factor: 0.9              # fraction of the critical time step used by auto, in [0.001, 1]
bodies:
  - name: cube                  # required, unique
    type: cube                  # required
    cells: [4, 4, 4]            # required: cell-cubes along x, y, z;
                                # node (i, j, k) = (k*(ny+1) + j)*(nx+1) + i
    size: [0.4, 0.4, 0.4]       # m, edge lengths along x, y, z
    origin: [-0.2, -0.2, 0.3]   # m, position of node 0
    mass: 1.0                   # kg, total, spread evenly over the 125 nodes
    stiffness: 2000             # N/m, default for every family below
    damping: 0.1                # N*s/m, default for every family below
    edges: true                 # springs along the cell edges (or {stiffness, damping})
    face_diagonals: true        # both diagonals of every face
    space_diagonals: {stiffness: 1000}   # the four space diagonals of every cell
    pinned: []                  # none: the cube is free
