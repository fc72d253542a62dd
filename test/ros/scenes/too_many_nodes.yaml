# 40 x 40 = 1600 nodes: over the ~max_nodes of scene_access.test (1000).
bodies:
  - name: big
    type: cloth
    rows: 40
    cols: 40
    mass: 0.2
    stiffness: 500
