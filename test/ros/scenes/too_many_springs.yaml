# 30 x 30 = 900 nodes (under scene_access.test's ~max_nodes 1000) but 1740 edge + 1682 shear +
# 1680 bend = 5102 springs, over its ~max_springs (4000).
bodies:
  - name: dense
    type: cloth
    rows: 30
    cols: 30
    mass: 0.2
    stiffness: 500
    shear: {stiffness: 200}
    bend: {stiffness: 50}
