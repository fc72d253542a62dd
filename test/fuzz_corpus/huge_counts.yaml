bodies:
  - {name: c, type: cloth, rows: 100000, cols: 100000, mass: 1, stiffness: 1}
