# A mesh body (TetGen block shipped in config/meshes, path relative to the fuzzer's working
# directory: the repository root under scripts/test.sh); a missing file is a clean error too.
gravity: [0, 0, -9.81]
obstacles: [{name: table, type: plane, point: [0, 0, 0], normal: [0, 0, 1]}]
bodies:
  - name: tissue
    type: mesh
    file: config/meshes/tissue_block.node
    scale: 1.0
    youngs_modulus: 1.0e4
    density: 1000
    damping_ratio: 0.1
    pinned: [0, 1, 2, 3, 4, 5, 6]
  - {name: organ, type: mesh, file: config/meshes/icosphere.obj, scale: 0.03,
     origin: [0.1, 0, 0.1], mass: 0.05, stiffness: 50, bend: {stiffness: 5}}
