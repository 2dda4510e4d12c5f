# 60 robots in a larger arena, with the paper's tree: `swarmevo evolve experiments/examples/swarm-60.yaml --preset smoke`
format: swarmevo.experiment/1
name: composite-F2-60-robots
seed: 1000
preset: small
world:
  n_robots: 60
  arena_width: 85.0
  arena_height: 56.5
  nest_width: 14.0
  nest_center: [7.0, 28.25]
  decomp_center: [71.0, 28.25]
  decomp_radius: 5.5
  n_resources: 20
  n_packages: 10
  resource_x: [17.0, 83.0]
  resource_y: [1.0, 55.5]
  package_x: [19.0, 81.0]
  package_y: [3.0, 53.5]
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
description: 'The paper''s composite tree and training in a swarm of 60 robots: an arena of twice the area (85 ×
  56.5 m, the paper''s 60 × 40 scaled by √2), twice the resources and packages, the nest and the decomposition area
  moved with the walls, so the density of robots and objects is the paper''s.'
