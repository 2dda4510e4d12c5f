# composite-F2: the built-in arm `composite` under F2, as a document. `swarmevo evolve --experiment composite --fitness F2`
# gives the same stages and, with the same seed and preset, the same bits (tests/services/run/test_documents.py).
format: swarmevo.experiment/1
name: composite-F2
description: 'The paper''s composite controller (Sect. 3.2): three leaves evolved bottom-up under SPEC §4''s training
  rules, then an arbitrator over their frozen champions. Final fitness F2 (SPEC §5).'
seed: 1000
preset: small
world: {}
tree:
  name: allocation
  kind: arbitrator
  network: {hidden: 10}
  fitness: F2
  children:
  - name: exploration
    kind: leaf
    network:
      inputs: [ir0, ir1, ir2, ir3, ir4, ir5, ir6, ir7, robot_dist, robot_bearing]
      hidden: 10
      outputs: 2
    fitness: F_ex
    gripper: never
    training: {drives: always}
  - name: decomposition
    kind: leaf
    network:
      inputs: [ir0, ir1, ir2, ir3, ir4, ir5, ir6, ir7, decomp_bearing, package_dist, package_bearing, robot_dist,
        robot_bearing]
      hidden: 10
      outputs: 2
    fitness: F_de
    gripper: never
    training: {drives: package_in_view, otherwise: exploration}
  - name: transportation
    kind: leaf
    network:
      inputs: [ir0, ir1, ir2, ir3, ir4, ir5, ir6, ir7, nest_bearing, resource_dist, resource_bearing, holding]
      hidden: 10
      outputs: 2
    fitness: F_tr
    gripper: always
    training: {drives: resource_at_hand, otherwise: exploration}
