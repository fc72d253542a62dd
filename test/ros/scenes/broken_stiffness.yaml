# A scene ~load_scene must refuse: a negative stiffness (test_scene_access.py).
bodies:
  - name: cloth
    type: cloth
    rows: 3
    cols: 3
    mass: 0.1
    stiffness: -5
