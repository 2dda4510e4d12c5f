# A depth-2 tree: `swarmevo evolve experiments/examples/depth-2.yaml --preset smoke --seed 1 --out DIR`
format: swarmevo.experiment/1
name: composite-F2-depth-2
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
  - name: handling
    kind: arbitrator
    network: {hidden: 10}
    fitness: F2
    training: {drives: object_in_view, otherwise: exploration}
    children:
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
description: 'A depth-2 task tree (the paper''s future work: more complex tasks): the root arbitrator picks between
  the exploration leaf and a second arbitrator, `handling`, which picks between decomposition and transportation.
  The leaves are the paper''s, trained by SPEC §4''s rules; `handling` is trained over their frozen champions where
  a package is in view or a resource is held or in view (elsewhere the exploration champion drives), under F2; then
  the root over exploration and handling, under F2.'
