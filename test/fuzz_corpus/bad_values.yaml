bodies:
  - {name: c, type: cloth, rows: 3, cols: 3, mass: -1, stiffness: .nan}
  - {name: t, type: custom, nodes: [[0, 0, 0, 1]], springs: [[0, 5, 1, 0]], pinned: [7]}
