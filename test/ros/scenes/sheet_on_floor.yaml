# A pinned floor (0.2 kg, corners pinned) and, 5 cm above its middle, a free 50 g sheet that
# falls on it and rests there, with contact between the bodies: at rest the floor carries the
# sheet's weight, 0.05 kg * 9.81 m/s^2 = 0.4905 N (~reaction/sheet/floor, averaged: one step's is
# off by up to 25 %, the pairs resolved one after the other). test_core's BodyContact scene.
frame_id: world
gravity: [0.0, 0.0, -9.81]
environment_damping: 5.0
time_step: auto
contact: {bodies: true, thickness: 0.005}
bodies:
  - {name: floor, type: cloth, rows: 9, cols: 9, size: [0.4, 0.4], origin: [0, 0, 0.5],
     mass: 0.2, stiffness: 500, pinned: [0, 8, 72, 80]}
  - {name: sheet, type: cloth, rows: 5, cols: 5, size: [0.2, 0.2], origin: [0.1, 0.1, 0.55],
     mass: 0.05, stiffness: 200}
