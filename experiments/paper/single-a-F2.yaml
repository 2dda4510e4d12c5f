# single-a-F2: the built-in arm `single-a` under F2, as a document. `swarmevo evolve --experiment single-a --fitness F2`
# gives the same stages and, with the same seed and preset, the same bits (tests/services/run/test_documents.py).
format: swarmevo.experiment/1
name: single-a-F2
description: 'The paper''s SingleA baseline: one network for the whole task, gripper always on. Final fitness F2
  (SPEC §5).'
seed: 1000
preset: small
world: {}
tree:
  name: single-a
  kind: leaf
  network:
    inputs: [ir0, ir1, ir2, ir3, ir4, ir5, ir6, ir7, robot_dist, robot_bearing, package_dist, package_bearing, resource_dist,
      resource_bearing, nest_bearing, decomp_bearing, holding, n_resources, n_packages, n_robots]
    hidden: 20
    outputs: 2
  fitness: F2
  gripper: always
