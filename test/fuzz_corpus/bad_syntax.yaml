bodies:
  - {name: c, type: cloth, rows: 3, cols: [3
    stifness: 5
