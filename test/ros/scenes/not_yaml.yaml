# Not YAML at all: ~load_scene must refuse it with the parser's message (test_scene_access.py).
bodies: [ {name: x, type: cloth,
