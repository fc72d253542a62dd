# A block of soft tissue from a tetrahedral mesh (config/meshes/tissue_block.node/.ele, written by
# scripts/make_meshes.py), given by its material, on a table and held at its base. Drag a node in
# rviz to indent or pull it; it wobbles with the damping ratio it was given.
frame_id: world                 # tf frame the positions are given in
gravity: [0.0, 0.0, -9.81]      # m/s^2
environment_damping: 0.0        # 1/s: the block's damping comes from damping_ratio alone
integrator: central_difference  # the paper's explicit scheme (Eqs. 4-11)
time_step: auto                 # s, or auto = safety_factor * critical time step (Eq. 9)
safety_factor: 0.9
obstacles:
  - {name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1]}   # nodes stay above z = 0
bodies:
  - name: tissue                # required, unique
    type: mesh                  # required: a .obj surface or a TetGen .node/.ele pair
    file: meshes/tissue_block.node   # required: relative to this file; the .ele is found beside it
    scale: 1.0                  # factor on the file's coordinates (m)
    origin: [-0.06, -0.04, 0.0] # m, added after scaling: the block is centred over the origin
    youngs_modulus: 1.0e4       # Pa: soft tissue; springs k = E sum(V_T) / l^2 on the tet edges
    poisson_ratio: 0.25         # the only value a spring mesh can represent (optional)
    density: 1000               # kg/m^3: masses rho V_T / 4 on the corners of each tetrahedron
    damping_ratio: 0.1          # of the lowest elastic mode (spring damping proportional to k)
    pinned: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22,
             23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34]   # the 35 nodes of the base, z = 0
