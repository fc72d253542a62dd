# A sweep of the default cloth (config/cloth.yaml): how far it stretches and where its free corner
# hangs after 2 s, over its edge stiffness and the environment's damping (3 x 3 = 9 runs).
#   rosrun mass_spring_sim mass_spring_sweep config/sweeps/cloth_stiffness.yaml --out cloth_sweep
scene: ../cloth.yaml          # the base scene, relative to this file
duration: 2.0                 # s of each run
parameters:                   # scene keys: a body or obstacle by its name, a list entry by index
  bodies.cloth.stiffness: [250, 500, 1000]                                # N/m
  environment_damping: {from: 0.05, to: 0.8, count: 3, scale: log}       # 1/s
combine: product              # every combination (zip: the i-th values together; random)
record: [max_strain, kinetic_energy, potential_energy, critical_time_step, state_hash]
final_nodes: {cloth: [380, 399]}   # the two free corners' final x, y, z
